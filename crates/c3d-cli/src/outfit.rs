//! `c3d outfit`.

use std::io::Write;
use std::path::PathBuf;

use c3d::garment::Kind;
use clap::{Subcommand, ValueEnum};

use crate::human::BodyArgs;
use crate::Outcome;

#[derive(Subcommand)]
pub enum OutfitCmd {
    /// Sample an outfit (garments, shaping, cuts, tightness, fabrics,
    /// elastics, textures) for a seed and write its rest-pose OBJs and
    /// outfit.json, from which `c3d simulate --outfit DIR` rebuilds it.
    #[command(after_help = "The OBJs are relative to the root joint of the rest body they fit (shape + tightness), \
        CLOTH3D's frame, the same as `c3d simulate` and `c3d dataset generate` write.\n\n\
        Examples:\n  c3d outfit sample --seed 7 --out out/outfit7\n  \
        c3d outfit sample --seed 3 --gender male --shape 1,-0.5 --tightness 0.2,-0.5 --out out/o3")]
    Sample {
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[command(flatten)]
        body: BodyArgs,
        /// γ as two numbers in [-1.5, 0.5] (default: drawn).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        tightness: Option<Vec<f32>>,
        #[arg(long, default_value = "out/outfit")]
        out: PathBuf,
    },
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
        OutfitCmd::Sample { seed, body, tightness, out } => {
            let tightness = match tightness.as_deref() {
                Some([a, b]) if [a, b].iter().all(|g| (-1.5..=0.5).contains(*g)) => Some([*a, *b]),
                Some(t) => anyhow::bail!("--tightness: {t:?} is not two numbers in [-1.5, 0.5]"),
                None => None,
            };
            let model = c3d::human::body_model(body.gender(), body.model_path())?;
            let (file, built) = c3d::outfit::sample_to(&out, &model, body.gender(), body.shape(), seed, tightness)?;
            for (b, g) in built.iter().zip(&file.outfit.garments) {
                writeln!(w, "{}: {} vertices, {}", b.name, b.mesh.positions.len(), b.fabric)?;
                let _ = g;
            }
            writeln!(w, "tightness {:?}; wrote {}/outfit.json", file.outfit.tightness, out.display())?;
            Ok(Outcome::Success)
        }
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
