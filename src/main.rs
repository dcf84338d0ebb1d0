//! The `grouprad` command line: a thin layer that parses arguments, calls the library and
//! turns its errors into messages on stderr and a non-zero exit code.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, CommandFactory, Parser, Subcommand};

use grouprad::scene::{self, MeshSettings, Scene, builtin};

#[derive(Parser)]
#[command(
    name = "grouprad",
    version,
    about = "Progressive radiosity with grouping of small patches (after Kok 1993)",
    long_about = "Progressive radiosity with grouping of small patches (after A. J. F. Kok, \
                  Grouping of patches in progressive radiosity, 1993).\n\n\
                  SCENE is the name of a built-in scene (see `grouprad scenes`) or the path of \
                  an OBJ file with its MTL materials (Kd = reflectance, Ke = emission)."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in scenes.
    Scenes,
    /// Print a scene's patches, vertices, objects, emitters, area, bounds and warnings.
    Info {
        /// A built-in scene name or an OBJ file.
        scene: String,
        #[command(flatten)]
        mesh: MeshArgs,
    },
    /// Write a scene as OBJ with an MTL file beside it (same name, .mtl).
    Export {
        /// A built-in scene name or an OBJ file.
        scene: String,
        /// The OBJ file to write.
        out: PathBuf,
        #[command(flatten)]
        mesh: MeshArgs,
    },
}

/// How the scene's surfaces are cut into patches.
#[derive(Args)]
struct MeshArgs {
    /// Subdivide patches so that no edge is longer than this (scene units).
    #[arg(long, value_name = "LENGTH", allow_negative_numbers = true)]
    max_edge: Option<f32>,
    /// Patches of one surface meeting at less than this angle share vertices (degrees).
    #[arg(long, value_name = "DEGREES", default_value_t = MeshSettings::default().crease_angle_degrees)]
    crease_angle: f32,
}

impl MeshArgs {
    fn settings(&self) -> Result<MeshSettings> {
        if let Some(edge) = self.max_edge {
            anyhow::ensure!(edge.is_finite() && edge > 0.0, "--max-edge {edge}: must be a positive length");
        }
        anyhow::ensure!(
            self.crease_angle.is_finite() && (0.0..=180.0).contains(&self.crease_angle),
            "--crease-angle {}: must be between 0 and 180 degrees",
            self.crease_angle
        );
        Ok(MeshSettings { max_edge: self.max_edge, crease_angle_degrees: self.crease_angle })
    }
}

fn load_scene(spec: &str, mesh: &MeshArgs) -> Result<Scene> {
    let scene = scene::load(spec, &mesh.settings()?)?;
    for warning in &scene.warnings {
        eprintln!("warning: {warning}");
    }
    Ok(scene)
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        None => {
            Cli::command().print_help()?;
            println!();
        }
        Some(Command::Scenes) => {
            for name in builtin::NAMES {
                println!("{name:<10} {}", builtin::describe(name));
            }
        }
        Some(Command::Info { scene, mesh }) => {
            let scene = scene::load(&scene, &mesh.settings()?)?;
            print!("{}", grouprad::scene::summary(&scene));
        }
        Some(Command::Export { scene, out, mesh }) => {
            let scene = load_scene(&scene, &mesh)?;
            scene::obj::write(&scene, &out).with_context(|| format!("{}: cannot write", out.display()))?;
            println!(
                "wrote {} and {} ({} patches, {} objects)",
                out.display(),
                out.with_extension("mtl").display(),
                scene.patches.len(),
                scene.objects.len()
            );
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}
