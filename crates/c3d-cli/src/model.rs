//! `c3d model`: the learned garment model's data (issue 13). Only the
//! training-data export exists; `generate` and `eval` need the GCVAE,
//! which is not built yet.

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
        frame_offsets, frame_mask, frame_body (D x ...), frame_pose (D x 72), frame_static (D: its static row),\n  \
        frame_index (D), frame_registration_error_mm (D)\n  \
        segment (N: 21 body segments), and the pooling hierarchy, levels l = 0..5 (level 0 is the graph, level 5 one \
        node per segment): levelL_edges (E x 2), levelL_segment, levelL_pool (nodes of level L+1 x width: members \
        at level L, padded by repeating the first, for Gather + ReduceMax), levelL_unpool (nodes of level L: their \
        node at level L+1)\n\
        Skirts and dresses register only above the crotch: the paper's joined-legs topology is not built.\n\n\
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
    }
}
