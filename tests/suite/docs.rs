//! The README and `docs/` as a newcomer uses them: the README's example commands run and
//! succeed (its longer ones are parsed and validated by the command's own tests, in
//! `src/main.rs`), and every link in them resolves, to a file and to a heading in it.

use std::path::{Path, PathBuf};

use assert_cmd::cargo::cargo_bin_cmd;

use crate::common::scratch;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The `grouprad` command lines of the shell blocks under the README's heading `heading`, up to
/// the next heading of its level, each without its comment.
fn example_commands(readme: &str, heading: &str) -> Vec<Vec<String>> {
    let section = readme.split(&format!("\n## {heading}\n")).nth(1).expect("the README has the heading");
    let section = section.split("\n## ").next().unwrap();
    let mut commands = Vec::new();
    let mut in_block = false;
    for line in section.lines() {
        if line.starts_with("```") {
            in_block = !in_block && line == "```sh";
            continue;
        }
        let command = line.split(" #").next().unwrap().trim();
        if in_block && command.starts_with("grouprad ") {
            commands.push(command.split_whitespace().skip(1).map(String::from).collect());
        }
    }
    commands
}

/// The README's first block of examples, each run as a user would run it, in a folder of its
/// own: every one succeeds, and each file it names is written.
#[test]
fn the_readme_examples_run() {
    let readme = read(&root().join("README.md"));
    let all = example_commands(&readme, "Examples");
    // The block up to "Longer work:" runs; the rest is checked in `src/main.rs`.
    let quick = readme.split("\n## Examples\n").nth(1).unwrap().split("Longer work:").next().unwrap();
    let quick = example_commands(&format!("\n## Examples\n{quick}"), "Examples");
    assert!(quick.len() >= 5 && quick.len() < all.len(), "{quick:?} of {all:?}");
    let dir = scratch("readme");
    for args in &quick {
        let out = cargo_bin_cmd!("grouprad")
            .current_dir(&dir)
            .env("GROUPRAD_CACHE", dir.join("cache"))
            .args(args)
            .output()
            .unwrap();
        let said = |bytes: &[u8]| String::from_utf8_lossy(bytes).into_owned();
        assert!(out.status.success(), "grouprad {}: {}{}", args.join(" "), said(&out.stdout), said(&out.stderr));
        for written in args.iter().filter(|a| a.contains('.') && !a.starts_with('-')) {
            assert!(dir.join(written).is_file(), "grouprad {} wrote no {written}", args.join(" "));
        }
    }
}

/// A link's target: a file beside the page (or above it), and where it names one, a heading.
fn links(page: &str) -> Vec<String> {
    let mut found = Vec::new();
    for (i, _) in page.match_indices("](") {
        let rest = &page[i + 2..];
        if let Some(end) = rest.find(')') {
            found.push(rest[..end].to_string());
        }
    }
    found
}

/// GitHub's anchor of a heading: lower case, punctuation but hyphens dropped, spaces as
/// hyphens.
fn anchor(heading: &str) -> String {
    let text = heading.trim_start_matches('#').trim().to_lowercase();
    text.chars()
        .filter(|c| c.is_alphanumeric() || *c == '-' || *c == ' ' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(page: &str) -> Vec<String> {
    let mut in_code = false;
    let mut found = Vec::new();
    for line in page.lines() {
        if line.starts_with("```") {
            in_code = !in_code;
        } else if !in_code && line.starts_with('#') {
            found.push(anchor(line));
        }
    }
    found
}

/// Every link of the README and of `docs/` leads somewhere: the file exists, and the heading
/// it names is one of that file's.
#[test]
fn every_link_in_the_readme_and_docs_resolves() {
    let mut pages: Vec<PathBuf> = vec![root().join("README.md")];
    let docs = root().join("docs");
    pages.extend(
        std::fs::read_dir(&docs)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "md")),
    );
    assert!(pages.len() >= 5, "the README and the guide, method, results and architecture: {pages:?}");
    let mut broken = Vec::new();
    let mut checked = 0;
    for page in &pages {
        let text = read(page);
        for link in links(&text) {
            if link.starts_with("http://") || link.starts_with("https://") {
                continue;
            }
            checked += 1;
            let (file, heading) = link.split_once('#').map_or((link.as_str(), None), |(f, h)| (f, Some(h)));
            let target = if file.is_empty() { page.clone() } else { page.parent().unwrap().join(file) };
            if !target.exists() {
                broken.push(format!("{}: {link}: no such file", page.display()));
                continue;
            }
            if let Some(heading) = heading
                && !anchors(&read(&target)).iter().any(|a| a == heading)
            {
                broken.push(format!("{}: {link}: no such heading", page.display()));
            }
        }
    }
    assert!(checked > 20, "only {checked} links found");
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}
