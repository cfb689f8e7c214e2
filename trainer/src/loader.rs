//! Streaming batch loader: images are decoded and preprocessed on worker threads with a bounded
//! number of batches in flight; batches come out in a fixed order whatever the thread timing,
//! so a run is reproducible. Nothing but the pair list and the targets is held in memory.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::thread::JoinHandle;

use crossbeam_channel::{Receiver, Sender};
use dataset::prep::PrepConfig;
use dataset::reader::PairEntry;
use dataset::splitmix64;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::target::{RigScale, Target};
use crate::{Error, Result};

/// One training or evaluation sample: where its images are and its target in metres.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The pair.
    pub pair: PairEntry,
    /// Target values, metres.
    pub target: Vec<f64>,
    /// The target of the mirrored pair (the distance from camera 1), when mirror augmentation
    /// is on ([`add_mirror_targets`]).
    pub mirrored_target: Option<Vec<f64>>,
}

/// Give every sample the target of its mirror image ([`dataset::prep::PrepConfig::load_pair_mirrored`]):
/// the distance from camera 1, read from its label (for the disparity target, the disparity of
/// that distance). Mirror augmentation shows a pair that way, so the target is the other
/// camera's distance — for a symmetric parallel rig the same one.
pub fn add_mirror_targets(samples: &mut [Sample], target: Target) -> Result<()> {
    for s in samples {
        let label = s.pair.load_label()?;
        let distance_m = label.cameras[0].distance_m;
        s.mirrored_target = Some(vec![match target {
            Target::Disparity => {
                RigScale::of_label(&label, &s.pair.label)?.disparity_per_width(distance_m)
            }
            _ => distance_m,
        }]);
    }
    Ok(())
}

/// Which pairs of a pass are shown as their mirror image (both views flipped left to right and
/// swapped, [`dataset::prep::PrepConfig::load_pair_mirrored`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mirror {
    /// None: every pair as taken.
    Off,
    /// Training's augmentation: the samples with a mirrored target that [`is_mirrored`] picks
    /// with this seed, each shown with that target.
    Seeded(u64),
    /// Every pair, its target unchanged: the second half of inference's mirror average
    /// ([`crate::infer::Trained::mirror_average`]), for runs whose cameras stood equally far
    /// from the target in every training pair.
    All,
}

/// Whether the sample at `position` is shown mirrored in the pass seeded by `mirror_seed`: a
/// hash, half of the samples, another half each pass.
pub fn is_mirrored(mirror_seed: u64, position: usize) -> bool {
    splitmix64(mirror_seed ^ splitmix64(position as u64)) & 1 == 1
}

/// Read the targets of every pair (from `index.jsonl` for distances, else from the labels).
pub fn samples(pairs: Vec<PairEntry>, target: Target) -> Result<Vec<Sample>> {
    pairs
        .into_iter()
        .map(|pair| {
            let target = if target.from_index_only() {
                vec![pair.distance_m]
            } else {
                target.values(&pair.load_label()?, &pair.label)?
            };
            if let Some(v) = target.iter().find(|v| !v.is_finite()) {
                return Err(Error::Invalid(format!(
                    "{}: target value {v} is not finite",
                    pair.label.display()
                )));
            }
            Ok(Sample {
                pair,
                target,
                mirrored_target: None,
            })
        })
        .collect()
}

/// Whether a pair belongs to the validation set: a hash of (dataset position, pair index), so
/// the split depends on neither the seed nor the order pairs are listed in.
pub fn is_validation(dataset_ordinal: usize, index: u64, fraction: f64) -> bool {
    let h = splitmix64(index ^ ((dataset_ordinal as u64) << 48));
    (h >> 11) as f64 / (1u64 << 53) as f64 * 1.0 < fraction
}

/// Split samples into (training, validation); `roots` gives each dataset's ordinal.
pub fn split(all: Vec<Sample>, roots: &[PathBuf], fraction: f64) -> (Vec<Sample>, Vec<Sample>) {
    all.into_iter().partition(|s| {
        let ordinal = roots.iter().position(|r| *r == s.pair.root).unwrap_or(0);
        !is_validation(ordinal, s.pair.index, fraction)
    })
}

/// The sample order of one epoch: a shuffle seeded by (seed, epoch), or identity.
pub fn epoch_order(len: usize, seed: u64, epoch: u64, shuffle: bool) -> Vec<usize> {
    let mut order: Vec<usize> = (0..len).collect();
    if shuffle {
        let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(seed ^ splitmix64(epoch)));
        order.shuffle(&mut rng);
    }
    order
}

/// A batch of preprocessed inputs and normalisable targets.
#[derive(Debug, Clone)]
pub struct Batch {
    /// Samples in the batch.
    pub len: usize,
    /// `len × C × H × W` inputs in `[0, 1]`.
    pub inputs: Vec<f32>,
    /// `len × outputs` targets, metres.
    pub targets: Vec<f64>,
    /// The samples' positions in the sample list.
    pub indices: Vec<usize>,
}

/// Shared, read-only state of the workers.
struct Shared {
    samples: Arc<Vec<Sample>>,
    prep: PrepConfig,
    shape: [usize; 3],
    batches: Vec<Vec<usize>>,
    mirror: Mirror,
}

impl Shared {
    fn load(&self, job: usize) -> Result<Batch> {
        let ids = &self.batches[job];
        let per = self.shape.iter().product::<usize>();
        let mut inputs = Vec::with_capacity(ids.len() * per);
        let mut targets = Vec::new();
        for &i in ids {
            let s = &self.samples[i];
            let (mirrored, target) = match (self.mirror, &s.mirrored_target) {
                (Mirror::Seeded(seed), Some(target)) if is_mirrored(seed, i) => (true, target),
                (Mirror::All, _) => (true, &s.target),
                _ => (false, &s.target),
            };
            let [first, second] = &s.pair.images;
            let x = if mirrored {
                self.prep.load_pair_mirrored(first, second)?
            } else {
                self.prep.load_pair(first, second)?
            };
            if x.len() != per {
                return Err(Error::Invalid(format!(
                    "{}: after preprocessing the pair is {} values, the network expects {}×{}×{} \
                     (all images of a run must have the same size)",
                    s.pair.images[0].display(),
                    x.len(),
                    self.shape[0],
                    self.shape[1],
                    self.shape[2]
                )));
            }
            inputs.extend_from_slice(&x);
            targets.extend_from_slice(target);
        }
        Ok(Batch {
            len: ids.len(),
            inputs,
            targets,
            indices: ids.clone(),
        })
    }
}

/// Loader settings.
#[derive(Debug, Clone, Copy)]
pub struct LoaderConfig {
    /// Worker threads decoding images.
    pub workers: usize,
    /// Batches decoded ahead of the consumer (bounded queue depth).
    pub prefetch: usize,
}

/// An iterator over the batches of one pass, in order. Dropping it stops the workers.
pub struct BatchStream {
    jobs: Option<Sender<usize>>,
    results: Receiver<(usize, Result<Batch>)>,
    pending: BTreeMap<usize, Result<Batch>>,
    next: usize,
    issued: usize,
    total: usize,
    prefetch: usize,
    workers: Vec<JoinHandle<()>>,
}

impl BatchStream {
    /// Stream `order` (sample positions) cut into batches of `batch`, starting at batch `skip`.
    /// `mirror` says which pairs are loaded as their mirror image. (Eight arguments: each is a
    /// different thing a pass needs, none a setting that belongs to another.)
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        samples: Arc<Vec<Sample>>,
        prep: &PrepConfig,
        shape: [usize; 3],
        order: &[usize],
        batch: usize,
        skip: usize,
        config: LoaderConfig,
        mirror: Mirror,
    ) -> Self {
        let batches: Vec<Vec<usize>> = order.chunks(batch.max(1)).map(<[usize]>::to_vec).collect();
        let total = batches.len();
        let shared = Arc::new(Shared {
            samples,
            prep: prep.clone(),
            shape,
            batches,
            mirror,
        });
        let (job_tx, job_rx) = crossbeam_channel::unbounded::<usize>();
        let (res_tx, res_rx) = crossbeam_channel::unbounded();
        let workers = (0..config.workers.max(1))
            .map(|_| {
                let (jobs, results, shared) = (job_rx.clone(), res_tx.clone(), shared.clone());
                std::thread::spawn(move || {
                    for job in jobs {
                        if results.send((job, shared.load(job))).is_err() {
                            break;
                        }
                    }
                })
            })
            .collect();
        let mut stream = BatchStream {
            jobs: Some(job_tx),
            results: res_rx,
            pending: BTreeMap::new(),
            next: skip.min(total),
            issued: skip.min(total),
            total,
            prefetch: config.prefetch.max(1),
            workers,
        };
        stream.refill();
        stream
    }

    /// Batches in this pass (including skipped ones).
    pub fn total(&self) -> usize {
        self.total
    }

    fn refill(&mut self) {
        // Only `prefetch` batches are ever decoded but not yet consumed: bounded memory.
        while self.issued < self.total && self.issued < self.next + self.prefetch {
            if let Some(tx) = &self.jobs {
                let _ = tx.send(self.issued);
            }
            self.issued += 1;
        }
    }
}

impl Iterator for BatchStream {
    type Item = Result<Batch>;

    fn next(&mut self) -> Option<Result<Batch>> {
        if self.next >= self.total {
            return None;
        }
        let item = loop {
            if let Some(b) = self.pending.remove(&self.next) {
                break b;
            }
            match self.results.recv() {
                Ok((job, b)) => {
                    self.pending.insert(job, b);
                }
                Err(_) => break Err(Error::Invalid("loader workers stopped unexpectedly".into())),
            }
        };
        self.next += 1;
        self.refill();
        Some(item)
    }
}

impl Drop for BatchStream {
    fn drop(&mut self) {
        self.jobs = None; // workers see a closed job channel and exit
        while self.results.try_recv().is_ok() {}
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}
