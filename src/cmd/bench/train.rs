//! `parallax bench train`: training and inference samples/s of the thesis networks, batch 20.

use std::collections::BTreeMap;

use trainer::bench::{Throughput, measure};

/// Arguments of `parallax bench train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON: {"thesis-a": {"train_samples_per_s": .., "infer_samples_per_s": ..}, ...}.
    #[arg(long)]
    pub json: bool,
    /// Timed batches per network.
    #[arg(long, default_value_t = 20)]
    pub iters: usize,
    /// Untimed warm-up batches.
    #[arg(long, default_value_t = 3)]
    pub warmup: usize,
    /// Batch size.
    #[arg(long, default_value_t = 20)]
    pub batch: usize,
    /// Also measure the default `parallax` network (2×48×64 input).
    #[arg(long)]
    pub all: bool,
}

/// Run the benchmark.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut nets: Vec<(&str, [usize; 3], usize)> =
        vec![("thesis-a", [1, 48, 128], 1), ("thesis-b", [3, 48, 128], 3)];
    if args.all {
        nets.push(("parallax", [2, 48, 64], 1));
    }
    let mut results: BTreeMap<String, Throughput> = BTreeMap::new();
    for (name, input, outputs) in nets {
        let t = measure(
            name,
            input,
            outputs,
            args.batch,
            args.warmup,
            args.iters.max(1),
        )?;
        if !args.json {
            println!(
                "{name:<9} input {}×{}×{}  batch {}: train {:7.1} samples/s   inference {:7.1} samples/s",
                input[0],
                input[1],
                input[2],
                args.batch,
                t.train_samples_per_s,
                t.infer_samples_per_s
            );
        }
        results.insert(name.to_string(), t);
    }
    if args.json {
        println!("{}", serde_json::to_string(&results)?);
    }
    Ok(())
}
