//! `c3d outfit`.

use std::io::Write;
use std::path::PathBuf;

use c3d::garment::Kind;
use clap::{Subcommand, ValueEnum};

use crate::human::BodyArgs;
use crate::Outcome;

#[derive(Subcommand)]
pub enum OutfitCmd {
    /// Write the raw garment templates (t-shirt, top, trousers, skirt) on a
    /// body's mean shape in the rest pose, and templates.json (loops, regions).
    #[command(after_help = "Examples:\n  c3d outfit templates --out out/templates\n  \
        c3d outfit templates --gender male --out out/templates-male")]
    Templates {
        #[command(flatten)]
        body: BodyArgs,
        #[arg(long, default_value = "out/templates")]
        out: PathBuf,
    },
}

/// A garment type on the command line.
#[derive(Clone, Copy, ValueEnum)]
pub enum KindArg {
    Tshirt,
    Top,
    Trousers,
    Skirt,
}

impl From<KindArg> for Kind {
    fn from(k: KindArg) -> Kind {
        match k {
            KindArg::Tshirt => Kind::Tshirt,
            KindArg::Top => Kind::Top,
            KindArg::Trousers => Kind::Trousers,
            KindArg::Skirt => Kind::Skirt,
        }
    }
}

pub fn run(cmd: OutfitCmd, w: &mut dyn Write) -> anyhow::Result<Outcome> {
    match cmd {
        OutfitCmd::Templates { body, out } => {
            let model = c3d::human::body_model(body.gender(), body.model_path())?;
            let templates = c3d::outfit::templates(&model, &Kind::ALL)?;
            c3d::outfit::write_templates(&out, &templates)?;
            for t in &templates {
                let loops: Vec<String> = t.loops.iter().map(|(n, l)| format!("{n:?} {}", l.len())).collect();
                writeln!(
                    w,
                    "{}: {} vertices, {} triangles, loops: {}",
                    t.kind.name(),
                    t.mesh.positions.len(),
                    t.mesh.faces.len(),
                    loops.join(", ")
                )?;
            }
            writeln!(w, "wrote {}/{{Tshirt,Top,Trousers,Skirt}}.obj and templates.json", out.display())?;
            Ok(Outcome::Success)
        }
    }
}
