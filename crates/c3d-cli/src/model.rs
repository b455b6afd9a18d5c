//! `c3d model`: the learned garment model (issue 13): its training data
//! (`export-data`), generation from a trained decoder (`generate`) and
//! the paper's Tab. 3 on a dataset's held-out split (`eval`).

use std::io::Write;
use std::path::PathBuf;

use clap::Subcommand;

use crate::Outcome;

#[derive(Subcommand)]
pub enum ModelCmd {
    /// Register every garment of a dataset onto the body graph (the body without head, hands and
    /// feet) as offsets and a mask, and write the GCVAE's training arrays as one .npz.
    #[command(
        after_help = "Arrays (N graph vertices; S static rows, one per garment of each sample: its rest OBJ on \
        the rest body of shape + tightness; D dynamic rows, one per garment and --every-th frame: its PC16 frame \
        on the body posed by that frame's theta; every position relative to the root joint, before zrot):\n  \
        graph_vertices (N: the body vertex of each graph vertex), graph_faces (F x 3, graph indices)\n  \
        offsets (S x N x 3, m), mask (S x N, 0/1), body (S x N x 3), shape (S x 10), gender (S: 0 female, 1 male),\n  \
        tightness (S x 2), garment (S: 0 Tshirt, 1 Top, 2 Trousers, 3 Skirt, 4 Jumpsuit, 5 Dress),\n  \
        split (S: 0 train, 1 test), sample (S: index of the sample folder in name order),\n  \
        registration_error_mm (S: mean distance of the garment's vertices to the surface rebuilt from the offsets)\n  \
        frame_offsets, frame_mask, frame_body (D x ...), frame_pose (D x 72), frame_clip_pose (D x 4 x 72: theta of \
        the frames 9, 6, 3 and 0 before the row's, clamped at the first: DVAE's 12-frame clip), frame_static (D: its static row),\n  \
        frame_index (D), frame_registration_error_mm (D)\n  \
        segment (N: 21 body segments), and the pooling hierarchy, levels l = 0..5 (level 0 is the graph, level 5 one \
        node per segment): levelL_edges (E x 2), levelL_segment, levelL_pool (nodes of level L+1 x width: members \
        at level L, padded by repeating the first, for Gather + ReduceMax), levelL_unpool (nodes of level L: their \
        node at level L+1)\n\
        Skirts and dresses register on the skirt topology (the paper's, inner legs joined; topology (S): 1 there): \
        skirt_faces (F' x 3), levelL_skirt_edges (its edges at each level, through the same pooling); a skirt's \
        frames take the graph points of its rest registration.\n\n\
        Example:\n  c3d model export-data samples --out samples.npz\n  \
        python3 -c \"import numpy as np; d = np.load('samples.npz'); print(d['offsets'].shape)\""
    )]
    ExportData {
        /// The dataset folder (as `c3d dataset generate` writes it).
        dataset: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Register every N-th recorded frame as a dynamic row (0: static rows only).
        #[arg(long, default_value_t = 10)]
        every: usize,
    },
    /// A garment from a trained SVAE decoder, with no simulation: take or sample the garment code
    /// z, decode offsets and mask on the body graph of this body, keep the masked faces, smooth
    /// the boundary (Eq. 6). Writes <NAME>.obj, generated.json and preview.png; with --motion also <NAME>.pc16
    /// and info.mat, in a dataset sample's layout (c3d export gltf reads it).
    #[command(after_help = "ONNX Runtime's library comes from ORT_DYLIB_PATH (the onnxruntime wheel's \
        libonnxruntime.so; tools/test.sh installs it in .venv).\n\n\
        Examples:\n  c3d model generate --model assets/models/svae_decoder.onnx --seed 3 --out out/gen3\n  \
        c3d model generate --model assets/models/svae_decoder.onnx --gender male --shape 1,-0.5 \
        --tightness 0.2,-0.5 --motion walk --frames 60 --out out/gen-walk")]
    /// The paper's Tab. 3 for a trained SVAE on a dataset's held-out split: surface error (mm),
    /// normals (rad), mask IoU and KL, overall and per garment type, beside the paper's figures.
    #[command(after_help = "Rows are those tools/gcvae/train.py trains on: a --static dataset's draped \
        frames, else each garment's rest OBJ. z is the encoder's mean.\n\n\
        Example:\n  c3d model eval --model assets/models/svae_decoder.onnx --data static-samples")]
    Eval {
        /// The decoder (svae_decoder.onnx; with --svae-encoder, dvae_decoder.onnx).
        #[arg(long)]
        model: PathBuf,
        /// The encoder (default: svae_encoder.onnx, or with --svae-encoder dvae_encoder.onnx, beside --model).
        #[arg(long)]
        encoder: Option<PathBuf>,
        /// SVAE's encoder, which codes each frame's static garment (z_s): --model is then a DVAE
        /// decoder, measured as the paper's Tab. 4 on the frames of the held-out split.
        #[arg(long)]
        svae_encoder: Option<PathBuf>,
        /// DVAE: every N-th frame of each sample.
        #[arg(long, default_value_t = 10, requires = "svae_encoder")]
        every: usize,
        /// The dataset folder.
        #[arg(long)]
        data: PathBuf,
    },
    Generate {
        /// The decoder (svae_decoder.onnx, as tools/gcvae/train.py exports it).
        #[arg(long)]
        model: PathBuf,
        /// female or male.
        #[arg(long, default_value = "female", value_parser = crate::human::parse_gender)]
        gender: c3d::Gender,
        /// Shape β as comma-separated numbers (missing ones are 0).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        shape: Vec<f32>,
        /// γ as two numbers.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, default_value = "0,0")]
        tightness: Vec<f32>,
        /// The garment code z: 128 comma-separated numbers (default: drawn with --seed).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, conflicts_with = "seed")]
        garment_code: Option<Vec<f32>>,
        /// Seed of z ~ N(0, I).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// A built-in motion, an AMASS .npz or a CMU .bvh: the garment follows the body.
        #[arg(long)]
        motion: Option<String>,
        /// Frames of the motion to write.
        #[arg(long, default_value_t = 300, requires = "motion")]
        frames: usize,
        /// DVAE's decoder (dvae_decoder.onnx): each frame of the motion decoded on the posed body,
        /// conditioned on the pose clip and the garment code, so the garment wrinkles and swings
        /// (without it, every vertex is skinned to its body vertex).
        #[arg(long, requires = "motion")]
        dynamic: Option<PathBuf>,
        /// The topology to decode on: body, or skirt (the paper's joined inner legs) for skirts and
        /// dresses. The networks take it as an input, as they were trained.
        #[arg(long, default_value = "body", value_parser = ["body", "skirt"])]
        topology: String,
        /// The garment's file name stem.
        #[arg(long, default_value = "Garment")]
        name: String,
        /// Garments to make, with seeds --seed, --seed + 1, ... from one opened model, each in
        /// its own folder OUT/0000, OUT/0001, ...
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=100_000), conflicts_with = "garment_code")]
        count: u64,
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(cmd: ModelCmd, w: &mut dyn Write) -> anyhow::Result<Outcome> {
    match cmd {
        ModelCmd::ExportData { dataset, out, every } => {
            let e = c3d::dataset::export_training(&dataset, &out, every)?;
            writeln!(
                w,
                "wrote {}: {} samples, {} static and {} dynamic rows on {} graph vertices",
                out.display(),
                e.samples,
                e.static_rows,
                e.dynamic_rows,
                e.graph_vertices
            )?;
            writeln!(
                w,
                "registration error (per row: mean and p95 distance of the garment to its rebuilt surface, averaged):"
            )?;
            for (what, errors) in [("rest", &e.errors), ("frames", &e.frame_errors)] {
                for (name, (n, mean, p95)) in errors {
                    writeln!(
                        w,
                        "  {what:<6} {name:<9} {n:>4} rows  mean {:5.1} mm  p95 {:5.1} mm",
                        mean * 1e3,
                        p95 * 1e3
                    )?;
                }
            }
            Ok(Outcome::Success)
        }
        ModelCmd::Eval { model, encoder, svae_encoder, every, data } => {
            if let Some(svae) = svae_encoder {
                let encoder = encoder.unwrap_or_else(|| model.with_file_name("dvae_encoder.onnx"));
                let e = c3d::evaluate::evaluate_dynamic(&model, &encoder, &svae, None, &data, every)?;
                return tab4(w, &e, &data);
            }
            let encoder = encoder.unwrap_or_else(|| model.with_file_name("svae_encoder.onnx"));
            let e = c3d::evaluate::evaluate(&model, &encoder, None, &data)?;
            writeln!(
                w,
                "{} {} rows of {} ({} rows), z = the encoder's mean",
                e.all.0,
                e.split,
                data.display(),
                e.rows
            )?;
            writeln!(
                w,
                "{:<28} {:>5} {:>11} {:>12} {:>9} {:>7} {:>11}",
                "", "rows", "surface mm", "normals rad", "mask IoU", "KL", "garment mm"
            )?;
            let line = |w: &mut dyn Write, name: &str, n: usize, m: &c3d::evaluate::Measures| {
                let g = e.garment_mm.get(name).copied().unwrap_or(f64::NAN);
                writeln!(
                    w,
                    "{name:<28} {n:>5} {:>11.1} {:>12.2} {:>9.4} {:>7.3} {g:>11.1}",
                    m.surface_mm, m.normals_rad, m.mask_iou, m.kl
                )
            };
            line(w, "all", e.all.0, &e.all.1)?;
            for (name, (n, m)) in &e.by_garment {
                line(w, name, *n, m)?;
            }
            writeln!(
                w,
                "{:<28} {:>5} {:>11.1} {:>12.2} {:>9.4} {:>7.3} {:>11}",
                "paper, all (Tab. 3)", "", 14.3, 1.04, 0.9518, 0.982, "–"
            )?;
            writeln!(
                w,
                "surface: decoded against registered offsets, over the true mask's graph vertices; garment: the \
                 true garment's vertices to the decoded surface"
            )?;
            Ok(Outcome::Success)
        }
        ModelCmd::Generate {
            model,
            gender,
            shape,
            tightness,
            garment_code,
            seed,
            motion,
            frames,
            dynamic,
            topology,
            name,
            count,
            out,
        } => {
            let [t0, t1] = tightness[..] else {
                anyhow::bail!("--tightness: {tightness:?} is not two numbers");
            };
            let mut code = Some(garment_code.map_or(c3d::generate::Code::Seed(seed), c3d::generate::Code::Given));
            let start = std::time::Instant::now();
            let mut generator = c3d::generate::Generator::open(&model, None)?;
            let opened = start.elapsed().as_secs_f64();
            let mut decoding = 0.0;
            for k in 0..count {
                let dir = if count == 1 { out.clone() } else { out.join(format!("{k:04}")) };
                let motion = motion.as_deref().map(|m| (c3d::human::MotionRequest::new(m), frames));
                let req = c3d::generate::Request {
                    model: &model,
                    dynamic: dynamic.as_deref(),
                    library: None,
                    gender,
                    shape: &shape,
                    tightness: [t0, t1],
                    code: code.take().unwrap_or(c3d::generate::Code::Seed(seed + k)),
                    skirt: topology == "skirt",
                    motion,
                    name: &name,
                    out: &dir,
                };
                let g = generator.generate(&req)?;
                decoding += g.decode_seconds;
                let names: Vec<String> = g
                    .files
                    .iter()
                    .map(|f| f.file_name().map_or(String::new(), |n| n.to_string_lossy().into()))
                    .collect();
                writeln!(
                    w,
                    "decoded in {:.1} ms: {} of {} graph vertices kept; {} vertices, {} faces, {} frames; wrote {}/{{{}}}",
                    g.decode_seconds * 1e3,
                    g.kept,
                    g.graph_vertices,
                    g.vertices,
                    g.faces,
                    g.frames,
                    dir.display(),
                    names.join(", ")
                )?;
            }
            writeln!(
                w,
                "{count} garment{} from one session: model opened in {:.1} ms, {:.1} ms a decode, {:.1} ms a garment in all",
                if count == 1 { "" } else { "s" },
                opened * 1e3,
                decoding * 1e3 / count as f64,
                start.elapsed().as_secs_f64() * 1e3 / count as f64
            )?;
            Ok(Outcome::Success)
        }
    }
}

/// DVAE's measures beside the paper's Tab. 4 (its full model on 4 frames).
fn tab4(w: &mut dyn Write, e: &c3d::evaluate::Evaluation, data: &std::path::Path) -> anyhow::Result<Outcome> {
    const PAPER: [(&str, f64, f64); 7] = [
        ("Top", 20.1, 1.23),
        ("Tshirt", 28.0, 1.28),
        ("Trousers", 18.5, 0.86),
        ("Skirt", 33.2, 0.89),
        ("Jumpsuit", 26.1, 1.09),
        ("Dress", 32.2, 1.11),
        ("all", 26.1, 1.08),
    ];
    writeln!(w, "{} {} frames of {}, z_s and z_d = the encoders' means", e.all.0, e.split, data.display())?;
    writeln!(
        w,
        "{:<10} {:>5} {:>11} {:>12} {:>7} {:>14}   paper (Tab. 4, 4 frames)",
        "", "rows", "surface mm", "normals rad", "KL", "body alone mm"
    )?;
    let line = |w: &mut dyn Write, name: &str, n: usize, m: &c3d::evaluate::Measures| {
        let paper =
            PAPER.iter().find(|p| p.0 == name).map_or("–".to_string(), |p| format!("{} mm, {} rad", p.1, p.2));
        let alone = e.body_alone_mm.get(name).copied().unwrap_or(f64::NAN);
        writeln!(
            w,
            "{name:<10} {n:>5} {:>11.1} {:>12.2} {:>7.3} {alone:>14.1}   {paper}",
            m.surface_mm, m.normals_rad, m.kl
        )
    };
    line(w, "all", e.all.0, &e.all.1)?;
    for (name, (n, m)) in &e.by_garment {
        line(w, name, *n, m)?;
    }
    Ok(Outcome::Success)
}
