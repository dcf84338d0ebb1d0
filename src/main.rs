//! The `grouprad` command line: a thin layer that parses arguments, calls the library and
//! turns its errors into messages on stderr and a non-zero exit code.

mod cli;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use cli::args::{MeshArgs, ReferenceArgs, ReportArgs, SolveArgs, load_scene, mesh_scene};
use grouprad::scene::{self, builtin};
use grouprad::solver::Groups;

#[derive(Parser)]
#[command(
    name = "grouprad",
    version,
    about = "Progressive radiosity with grouping of small patches (after Kok 1993)",
    long_about = "Progressive radiosity with grouping of small patches (after A. J. F. Kok, \
                  Grouping of patches in progressive radiosity, 1993).\n\n\
                  SCENE is the name of a built-in scene (see `grouprad scenes`) or the path of \
                  a scene file: OBJ with its MTL materials (Kd = reflectance, Ke = emission), \
                  glTF (.gltf, .glb: base colour and emission) or MGF (Radiance's lighting \
                  classics)."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Open the viewer on a scene: a live solve, groups by clicking, grouped against ungrouped
    /// side by side. `grouprad` alone opens it on `desk`.
    View {
        /// A built-in scene name, or an OBJ, glTF (.gltf, .glb) or MGF file.
        #[arg(default_value = "desk")]
        scene: String,
        #[command(flatten)]
        mesh: MeshArgs,
        /// Groups to start with: none, objects, auto or a groups JSON file (default: what the
        /// viewer kept for this scene, or at a first open automatic groups beside none).
        #[arg(long, value_name = "none|objects|auto|FILE.json")]
        groups: Option<grouprad::setup::GroupSource>,
        /// Measure the solve against this reference file (default: the one `grouprad
        /// reference` keeps for the scene, if there is one).
        #[arg(long, value_name = "FILE")]
        reference: Option<PathBuf>,
        /// The folder the kept references are in (as for `grouprad reference`).
        #[arg(long, value_name = "DIR")]
        cache: Option<PathBuf>,
    },
    /// List the built-in scenes.
    Scenes,
    /// Print a scene's patches, vertices, objects, emitters, area, bounds and warnings.
    Info {
        /// A built-in scene name, or an OBJ, glTF (.gltf, .glb) or MGF file.
        scene: String,
        #[command(flatten)]
        mesh: MeshArgs,
    },
    /// Solve a scene by progressive radiosity and write what was asked for.
    Solve(Box<SolveArgs>),
    /// Compute a converged reference solution of a scene, to measure solves against, and keep
    /// it in the cache (once: a later call finds it there).
    Reference(ReferenceArgs),
    /// Speed against error: solve the scene under a matrix of settings, measure each against
    /// its reference after every iteration, and write runs.csv, plots, pictures and a summary.
    Report(ReportArgs),
    /// Write a groups file for a scene: one group per named object (default: every object).
    Groups {
        /// A built-in scene name, or an OBJ, glTF (.gltf, .glb) or MGF file.
        scene: String,
        #[command(flatten)]
        mesh: MeshArgs,
        /// Objects to make groups of, separated by commas.
        #[arg(long, value_delimiter = ',')]
        objects: Vec<String>,
        /// The groups file to write (JSON).
        #[arg(long)]
        out: PathBuf,
    },
    /// Write a scene as OBJ with an MTL file beside it (same name, .mtl), or as binary glTF
    /// (.glb), by the file's extension.
    Export {
        /// A built-in scene name, or an OBJ or glTF file.
        scene: String,
        /// The file to write: FILE.obj or FILE.glb.
        out: PathBuf,
        #[command(flatten)]
        mesh: MeshArgs,
    },
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        None => {
            if !cfg!(feature = "viewer") {
                <Cli as clap::CommandFactory>::command().print_help()?;
                println!();
            }
            cli::view::view("desk", &MeshArgs::default(), None, None, None)?
        }
        Some(Command::View { scene, mesh, groups, reference, cache }) => {
            cli::view::view(&scene, &mesh, groups.as_ref(), reference.as_deref(), cache.as_deref())?
        }
        Some(Command::Scenes) => {
            for name in builtin::NAMES {
                println!("{name:<10} {}", builtin::describe(name));
            }
        }
        Some(Command::Info { scene, mesh }) => {
            let (scene, refined, preparation) = mesh_scene(&scene, &mesh)?;
            print!("{}", grouprad::scene::summary(&scene));
            if let Some(report) = refined {
                println!("mesh        {report}");
            }
            println!("prepared    {preparation}");
        }
        Some(Command::Solve(args)) => cli::solve::solve(&args)?,
        Some(Command::Reference(args)) => cli::reference::make_reference(&args)?,
        Some(Command::Report(args)) => cli::report::make_report(&args)?,
        Some(Command::Groups { scene, mesh, objects, out }) => {
            let (scene, _) = load_scene(&scene, &mesh)?;
            let groups =
                if objects.is_empty() { Groups::by_object(&scene) } else { Groups::of_objects(&scene, &objects)? };
            groups.save(&out, &scene).with_context(|| format!("{}: cannot write", out.display()))?;
            println!("wrote {} ({} groups)", out.display(), groups.len());
        }
        Some(Command::Export { scene, out, mesh }) => {
            let extension = out.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
            anyhow::ensure!(
                matches!(extension.as_deref(), Some("obj" | "glb")),
                "{}: the file to write must end in .obj or .glb",
                out.display()
            );
            let (scene, _) = load_scene(&scene, &mesh)?;
            let cannot = || format!("{}: cannot write", out.display());
            let counts = format!("{} patches, {} objects", scene.patches.len(), scene.objects.len());
            if extension.as_deref() == Some("glb") {
                scene::gltf::write_glb(&scene, None, &out).with_context(cannot)?;
                println!("wrote {} ({counts})", out.display());
            } else {
                scene::obj::write(&scene, &out).with_context(cannot)?;
                println!("wrote {} and {} ({counts})", out.display(), out.with_extension("mtl").display());
            }
        }
    }
    Ok(())
}

/// Output cut off by its reader (`grouprad info office | head`) ends the process quietly, as it
/// does other Unix tools, instead of making `println!` panic: Rust's runtime ignores SIGPIPE,
/// this gives it back its default.
#[cfg(unix)]
#[allow(unsafe_code)]
fn quiet_on_broken_pipe() {
    // SAFETY: setting a signal's disposition to its default at the start of `main`, before any
    // other thread exists, races with nothing.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn quiet_on_broken_pipe() {}

fn main() -> ExitCode {
    quiet_on_broken_pipe();
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scene a command names, where it names one.
    fn scene_of(command: &Command) -> Option<&str> {
        match command {
            Command::View { scene, .. }
            | Command::Info { scene, .. }
            | Command::Groups { scene, .. }
            | Command::Export { scene, .. } => Some(scene),
            Command::Solve(args) => Some(&args.scene),
            Command::Reference(args) => Some(&args.scene),
            Command::Report(args) => Some(&args.scene),
            Command::Scenes => None,
        }
    }

    /// The bare `grouprad` opens desk meshed as `grouprad view desk` meshes it: the same
    /// kept refinement and reference fit both.
    #[test]
    fn the_bare_command_meshes_as_view_does() {
        let Some(Command::View { mesh, .. }) = Cli::try_parse_from(["grouprad", "view", "desk"]).unwrap().command
        else {
            panic!("a view");
        };
        let (bare, view) = (MeshArgs::default(), mesh);
        assert_eq!(bare.settings().unwrap(), view.settings().unwrap());
        assert_eq!(bare.refinement().unwrap(), view.refinement().unwrap());
    }

    /// Every command of the README's shell blocks (its longer examples too, which the suite's
    /// `docs` tests do not run) parses, names a built-in scene and, for a solve, gives
    /// settings a solve accepts: none fails on what it was told.
    #[test]
    fn the_readme_commands_parse_and_validate() {
        let readme = include_str!("../README.md");
        let mut in_block = false;
        let mut checked = 0;
        for line in readme.lines() {
            if line.starts_with("```") {
                in_block = !in_block && line == "```sh";
                continue;
            }
            let command = line.split(" #").next().unwrap().trim();
            if !in_block || !command.starts_with("grouprad ") {
                continue;
            }
            let cli = Cli::try_parse_from(command.split_whitespace()).unwrap_or_else(|e| panic!("{command}: {e}"));
            let parsed = cli.command.expect("a command");
            if let Some(scene) = scene_of(&parsed) {
                assert!(builtin::NAMES.contains(&scene), "{command}: {scene} is not a built-in scene");
            }
            if let Command::Solve(args) = &parsed {
                args.settings().unwrap_or_else(|e| panic!("{command}: {e}"));
                args.mesh.settings().unwrap_or_else(|e| panic!("{command}: {e}"));
            }
            if let Command::Reference(args) = &parsed {
                args.method().unwrap_or_else(|e| panic!("{command}: {e}"));
            }
            checked += 1;
        }
        assert!(checked >= 10, "only {checked} commands found in the README");
    }
}
