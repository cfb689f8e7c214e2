//! Whether an answer can be trusted: every prediction carries a verdict — `ok`, `uncertain` or
//! `no_answer` — with its reason in words, from what the two views themselves show (classical
//! block matching, [`matching`]) set against what the network answered and what it was
//! trained on. A network answers a number for any input; these checks are how parallax says
//! when that number means nothing.
//!
//! The checks, in order; the first that fails decides:
//! 1. **Identical views** (no pixel differs by more than two grey levels, or the two photo
//!    files hold the same bytes, [`Answer::same_photo`]): no parallax, so the target is
//!    infinitely far or one image was given twice — `no_answer`.
//!    **Mirrored views** (inputs of unknown making, [`Answer::mirror_test`]): view 1
//!    mirrored left to right is view 2 up to rounding (their
//!    mean difference, a pixel or two off at most, is at most [`MIRRORED`]) and fits it
//!    more than 1 / [`MIRROR_RATIO`] times better than view 1 as given ([`mirror`]): a photo
//!    and its flipped copy, taken from one place — `no_answer`.
//! 2. **Texture**: fewer than [`MIN_TEXTURED`] of the blocks of either view have texture
//!    (black, white, saturated or featureless frames) — `no_answer`.
//! 3. **Correspondence**: fewer than [`MIN_COHERENT`] blocks of view 1 find a clear, two-way,
//!    coherent match along the same rows of view 2 (noise, two different scenes, views that
//!    are not a rectified pair) — `no_answer`. Only coherent matches count from here on.
//! 4. **Rows** (parallel rigs): the views do not line up row by row — their edges across the
//!    view lie in other rows ([`rows`]; correlation below [`MIN_ROW_ALIGNMENT`]): two
//!    scenes, one room from two unrelated viewpoints, or photos that are not a rectified
//!    pair — `no_answer`.
//! 5. **Parallax sign** (parallel rigs): at least [`MIN_COHERENT`] matches shift the wrong way
//!    and they outnumber the right way [`SWAP_RATIO`] to one, so view 2 stood to the left of
//!    view 1 (views swapped, or the rig the other way round) — `no_answer`.
//! 6. **Parallax at all**: nine in ten matches move by less than half a pixel — `no_answer`.
//! 7. **Disparity range** (runs that record their training camera and baseline): nothing in
//!    view moves by as much as the farthest training target did (everything is farther than
//!    the network can tell), or everything moves more than the nearest did — `no_answer`.
//! 8. **Pair check** (runs with a pair-check head, [`crate::pair_check`]): the network's own
//!    features score the input below the threshold where one in a hundred held-out pairs of
//!    its training recipe falls — unlike the pairs it can answer and like views swapped or of
//!    two scenes — `no_answer`.
//! 9. **Few matches**: fewer than [`FEW_COHERENT`] coherent matches (two different scenes
//!    often give a handful by chance) — `uncertain`.
//!    **Mixed parallax** (parallel rigs): at least [`MIN_COHERENT`] matches shift the wrong way
//!    and they number at least half the right-way ones, too many for chance — `uncertain`.
//! 10. **Cross-check**: nothing in view moves by the disparity the network's answer implies for
//!     its training camera and baseline — `uncertain`, with the nearest classical disparity.
//!     **At the target** (parallel rigs): the middle third of the view, where a rig aimed at its
//!     target sees it, holds at least [`MIN_CENTRAL`] coherent matches and none of them moves by
//!     that disparity — `uncertain` (something else in view agreed with the answer).
//!     **After a zoom** (photos whose middle was magnified for the network,
//!     [`Answer::zoom`]): the middle third, all target now, must hold at least
//!     [`MIN_CENTRAL`] coherent matches whose median lies within [`END_DISAGREEMENT`] of that
//!     disparity — `uncertain` otherwise.
//! 11. **Domain**: the answer lies outside the training distances or within [`EDGE`] of their
//!     ends (a target beyond an end gets an answer near it: the network saturates), or within
//!     [`END_BAND`] of an end while the target's own block matches move more than
//!     [`END_DISAGREEMENT`] less (far end) or more (near end) than the answer implies — the
//!     target may lie beyond that end —, or the input's aspect or camera differs from the
//!     training data's, or photos are answered for a camera or baseline assumed because none
//!     was given ([`crate::domain::TrainingData::assumed_rig`]) — `uncertain`.
//! 12. **Interval** (runs with an interval head, [`crate::interval`]): the answer's stated
//!     90 % interval reaches more than [`MAX_OK_HALF_WIDTH`] above it — the network itself
//!     cannot tell the distance that closely — `uncertain`.
//!
//! Otherwise `ok`. Disparities are `x₁ − x₂` in pixels of the network's input.

pub mod matching;
pub mod mirror;
pub mod rows;
mod shares;

use dataset::prep::{Layout, PrepConfig};
use serde::Serialize;

use crate::domain::{TrainingData, Warning};
use crate::pair_check::PairScore;
pub use matching::Plane;
use matching::{Matches, match_views};
pub use shares::VerdictShares;

/// The two views of a combined network input (CHW of `shape`, as
/// [`PrepConfig::combine`] lays them out), each grey: the mean of its channels.
pub fn views_of_input(x: &[f32], shape: [usize; 3], prep: &PrepConfig) -> [Plane; 2] {
    let [channels, height, width] = shape;
    let (c, w) = match prep.layout {
        Layout::Channels => (channels / 2, width),
        Layout::SideBySide => (channels, width / 2),
    };
    let at = |view: usize, ch: usize, y: usize, xx: usize| match prep.layout {
        Layout::Channels => x[((view * c + ch) * height + y) * w + xx],
        Layout::SideBySide => x[(ch * height + y) * 2 * w + view * w + xx],
    };
    [0, 1].map(|view| {
        let mut data = Vec::with_capacity(w * height);
        for y in 0..height {
            for xx in 0..w {
                data.push((0..c).map(|ch| at(view, ch, y, xx)).sum::<f32>() / c.max(1) as f32);
            }
        }
        Plane {
            width: w,
            height,
            data,
        }
    })
}

/// Check 12: the widest interval an `ok` answer may have, as the upper end's distance above
/// the answer (a fraction): ±10 %, the error an `ok` answer is to stay within. On the rendered
/// 1.5–8.7 m test families it turns 1.6–4.5 % of the answers `uncertain` (those were 6.9 % off
/// on average, the ones kept `ok` 0.8–1.9 %); on far targets beyond the training distances nine in ten
/// of those that passed the other checks (docs/lab-notes/intervals.md).
pub const MAX_OK_HALF_WIDTH: f64 = 0.10;
/// Check 1: views whose largest difference is at most this are the same image.
const IDENTICAL: f32 = 2.0 / 255.0;
/// Check 1: view 2 is view 1's mirror image when view 1 mirrored differs from it by at most
/// this on average (at the best shift, [`mirror::shifted_differences`]): a hundredth of a grey
/// level, a flipped copy up to the preprocessing's rounding. A mirror-symmetric target before
/// a featureless background, seen by a rig aimed at it, makes a true pair whose views are
/// nearly each other's mirror image: three such held-out rendered pairs in 8 000 came within
/// 0.02–0.21 grey levels, which a bound of a quarter level refused (docs/lab-notes/verdicts.md).
pub const MIRRORED: f64 = 0.01 / 255.0;
/// Check 1: and when view 1 mirrored fits view 2 more than this much better (the ratio of the
/// mean differences at the best shift) than view 1 as given, so that views nearly the same as
/// given are left to the other checks. [`MIRRORED`] is what separates: on 150 held-out rendered
/// pairs of three families the valid pairs' mirrored difference was at least 0.3 grey levels,
/// every mirror input's 0.000.
pub const MIRROR_RATIO: f64 = 0.2;
/// Check 2: the least share of textured blocks in each view.
pub const MIN_TEXTURED: f64 = 0.02;
/// Check 3: the fewest coherent matches that show two views of one scene. Two: on the
/// held-out rendered rooms one pair in a hundred has fewer, independent noise frames none.
pub const MIN_COHERENT: usize = 2;
/// Check 9: with fewer coherent matches than this the views may show two scenes (on the
/// held-out rendered rooms about one valid pair in twenty has fewer, and half the pairs of two
/// different rooms).
pub const FEW_COHERENT: usize = 6;
/// Check 4: the least row alignment ([`rows::row_alignment`]) of two views from a parallel
/// rig. Chosen on 100–300 pairs each of nine held-out rendered families: below it fall 9 of
/// their 1 537 `ok` answers (0.6 %) and 122 of the 149 inputs made of two pairs' views that
/// were answered `ok` (82 %); 0.3 kept one answer more and let 21 such inputs more through,
/// 0.45 cost five answers more. On the 1 000-pair families of `experiment generalise` it
/// refuses 0–9 `ok` answers per family (at most 1.1 %; docs/lab-notes/row-alignment.md).
pub const MIN_ROW_ALIGNMENT: f64 = 0.4;
/// Check 5: how many times the wrong-way matches must outnumber the right-way ones.
pub const SWAP_RATIO: usize = 2;
/// Matches shifting less than this (pixels) count as no shift.
const NO_SHIFT_PX: f64 = 0.5;
/// Checks 7 and 10: a disparity counts as the one sought when within this fraction of it, plus
/// [`SLACK_PX`].
const TOLERANCE: f64 = 0.15;
/// Check 11: answers this close (a fraction of the end) to either end of the training
/// distances are uncertain: on a 0.2 m rig, targets 1.8–2.3 m away (9–11.5 m for the 1 m
/// training rig, beyond its 8.7 m) were answered 7.5–8.7 m, up to 37 % off.
pub const EDGE: f64 = 0.1;
/// Check 11: answers within this fraction of an end of the training distances are asked
/// whether the target's own block matches put it beyond that end. The network's answers for
/// targets just beyond the far end pile up 10–14 % below it (far targets in halls, 8.7–9.2 m:
/// answered 7.5–7.8 m, `ok`, 14–15 % off), outside [`EDGE`].
pub const END_BAND: f64 = 0.2;
/// Check 11: how much less (far end) or more (near end) the target's block matches may move
/// than the answer implies, as a fraction of the implied disparity. Chosen on the 1 000-pair
/// families of `experiment generalise` and the held-out photographs: at 8 % it turns 10 of
/// about 6 200 `ok` answers `uncertain` that were within 10 % and 6 of the 7 `ok` answers
/// near the far end that were more than 10 % off, the three far targets among them
/// (docs/lab-notes/verdicts.md).
pub const END_DISAGREEMENT: f64 = 0.08;
/// Checks 7 and 10: an absolute slack, for sub-pixel error at small disparities.
const SLACK_PX: f64 = 1.0;
/// Checks 7 and 10: blocks needed to count a disparity as present: at least this many, and at
/// least [`MIN_SUPPORT_SHARE`] of the matches (a few matches are always wrong).
const MIN_SUPPORT: usize = 2;
/// See [`MIN_SUPPORT`].
const MIN_SUPPORT_SHARE: f64 = 0.03;
/// Check 10 at the target: coherent matches the middle third of the view must hold before
/// it speaks for the target (fewer: a textureless or tiny target, and nothing is said).
const MIN_CENTRAL: usize = 4;

/// How far an answer can be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VerdictKind {
    /// The views and the answer agree with what the network was trained on.
    Ok,
    /// An answer, but something about it or the input is off; see the reason.
    Uncertain,
    /// The input has no answer the network can give; the number printed means nothing.
    NoAnswer,
}

impl VerdictKind {
    /// The name in text and JSON: `ok`, `uncertain`, `no_answer`.
    pub fn name(self) -> &'static str {
        match self {
            VerdictKind::Ok => "ok",
            VerdictKind::Uncertain => "uncertain",
            VerdictKind::NoAnswer => "no_answer",
        }
    }
}

/// What block matching found between the two views, in numbers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StereoEvidence {
    /// Blocks on the matching grid.
    pub blocks: usize,
    /// Share of textured blocks, view 1 and view 2.
    pub textured: [f64; 2],
    /// Blocks of view 1 with a clear two-way match in view 2.
    pub matched: usize,
    /// Of them, the coherent ones (a neighbour matched with nearly the same disparity).
    pub coherent: usize,
    /// 10th, 50th and 90th percentile of the coherent matches' disparities, input pixels
    /// (`None` without any).
    pub disparity_px: Option<[f64; 3]>,
    /// Coherent matches shifting the right way (disparity above ½ px) and the wrong way
    /// (below −½ px).
    pub shifts: [usize; 2],
    /// The largest difference between the views, in `[0, 1]`.
    pub max_difference: f64,
    /// Coherent matches in the middle third of the view (both ways).
    pub central: usize,
    /// 10th, 50th and 90th percentile of the middle third's coherent matches' disparities,
    /// input pixels (`None` without any).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub central_disparity_px: Option<[f64; 3]>,
    /// The mean absolute difference of view 2 and view 1 at the horizontal shift within two
    /// pixels that fits best, `[view 1 as given, view 1 mirrored]`, in `[0, 1]` ([`mirror`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shifted_difference: Option<[f64; 2]>,
    /// How well the views line up row by row (`-1 … 1`, [`rows::row_alignment`]): the
    /// correlation of their profiles of edges across the view; `None` without any edge.
    pub row_alignment: Option<f64>,
    #[serde(skip)]
    disparities: Vec<f32>,
    #[serde(skip)]
    central_disparities: Vec<f32>,
}

impl StereoEvidence {
    /// Match the two views and summarise.
    pub fn measure(first: &Plane, second: &Plane) -> StereoEvidence {
        let Matches {
            blocks,
            textured,
            matched,
            disparities_px,
            central_px,
        } = match_views(first, second);
        let share = |n: usize, of: usize| n as f64 / of.max(1) as f64;
        let max_difference = if first.data.len() == second.data.len() {
            first
                .data
                .iter()
                .zip(&second.data)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max)
        } else {
            1.0
        };
        let quantiles = |sorted: &[f32]| {
            let at = |q: f64| f64::from(sorted[((sorted.len() - 1) as f64 * q).round() as usize]);
            (!sorted.is_empty()).then(|| [at(0.1), at(0.5), at(0.9)])
        };
        StereoEvidence {
            blocks,
            textured: [share(textured[0], blocks), share(textured[1], blocks)],
            matched,
            coherent: disparities_px.len(),
            disparity_px: quantiles(&disparities_px),
            shifts: [
                disparities_px
                    .iter()
                    .filter(|&&d| f64::from(d) > NO_SHIFT_PX)
                    .count(),
                disparities_px
                    .iter()
                    .filter(|&&d| f64::from(d) < -NO_SHIFT_PX)
                    .count(),
            ],
            max_difference: f64::from(max_difference),
            central: central_px.len(),
            central_disparity_px: quantiles(&central_px),
            shifted_difference: mirror::shifted_differences(first, second),
            row_alignment: rows::row_alignment(
                first,
                second,
                disparities_px
                    .get(disparities_px.len() / 2)
                    .map_or(0.0, |&d| f64::from(d)),
            ),
            disparities: disparities_px,
            central_disparities: central_px,
        }
    }

    /// What the middle of the view moves by, pixels: the median of the middle third's coherent
    /// matches when it holds at least [`MIN_CENTRAL`] (where a rig aimed at its target sees
    /// it), else the median of all; `None` without any match.
    pub fn middle_disparity_px(&self) -> Option<f64> {
        match self.central_disparity_px {
            Some([_, median, _]) if self.central >= MIN_CENTRAL => Some(median),
            _ => self.disparity_px.map(|[_, median, _]| median),
        }
    }

    /// Coherent matches of the middle third with a disparity in `[lo, hi]`, ascending (as
    /// [`Matches::central_px`] keeps them).
    fn central_within(&self, lo: f64, hi: f64) -> Vec<f64> {
        self.central_disparities
            .iter()
            .map(|&d| f64::from(d))
            .filter(|d| (lo..=hi).contains(d))
            .collect()
    }

    /// Matches with a disparity in `[lo, hi]`.
    fn count_within(&self, lo: f64, hi: f64) -> usize {
        self.disparities
            .iter()
            .filter(|&&d| (lo..=hi).contains(&f64::from(d)))
            .count()
    }

    /// The match disparity nearest to `d`.
    fn nearest(&self, d: f64) -> Option<f64> {
        self.disparities
            .iter()
            .map(|&v| f64::from(v))
            .min_by(|a, b| (a - d).abs().total_cmp(&(b - d).abs()))
    }

    /// Whether `count` matches are enough to say a disparity is present ([`MIN_SUPPORT`]).
    fn supported(&self, count: usize) -> bool {
        count >= MIN_SUPPORT && count as f64 >= MIN_SUPPORT_SHARE * self.disparities.len() as f64
    }

    /// Share of matches shifting by less than [`NO_SHIFT_PX`].
    fn unshifted(&self) -> f64 {
        self.disparities
            .iter()
            .filter(|&&d| f64::from(d).abs() < NO_SHIFT_PX)
            .count() as f64
            / self.disparities.len().max(1) as f64
    }
}

/// Whether every training pair of a run came from the parallel rig, whose disparities are all
/// positive and `fx·B/Z` (checks 5, 7, 9 and 10 rely on it).
pub fn parallel_only(training: &TrainingData) -> bool {
    training.rigs == ["parallel"]
}

/// The stereo geometry a run was trained on, at the network's input size: what turns a
/// distance into a disparity (`d = fx·B/Z` for a parallel rig).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainedGeometry {
    /// The training camera's focal length at the input's view width, pixels.
    pub fx_px: f64,
    /// The training rigs' baselines, metres, `[min, max]`.
    pub baseline_m: [f64; 2],
    /// The training targets' distances, metres, `[min, max]`.
    pub distance_m: [f64; 2],
}

impl TrainedGeometry {
    /// The geometry of a run's training data for views `view_width` pixels wide; `None` when
    /// the run was not trained on the parallel rig only, or records no camera or baseline.
    /// A disparity run answers on its reference rig (the middle training camera and baseline,
    /// [`TrainingData::reference_rig`]) over the distances its training disparities mean there.
    pub fn of(training: &TrainingData, view_width: usize) -> Option<TrainedGeometry> {
        if !parallel_only(training) {
            return None;
        }
        let k = training.images.intrinsics.as_ref()?;
        let fx_px = 0.5 * (k.fx_per_width[0] + k.fx_per_width[1]) * view_width as f64;
        let baseline_m = match training.reference_rig() {
            Some(rig) => [rig.baseline_m; 2],
            None => training.baseline_m?,
        };
        Some(TrainedGeometry {
            fx_px,
            baseline_m,
            distance_m: training.answer_distance_m(),
        })
    }

    /// The disparities the training targets showed, pixels, `[min, max]`.
    pub fn disparity_range_px(&self) -> [f64; 2] {
        [
            self.fx_px * self.baseline_m[0] / self.distance_m[1],
            self.fx_px * self.baseline_m[1] / self.distance_m[0],
        ]
    }

    /// The disparities a target at `distance_m` showed on the training rigs, `[min, max]`.
    pub fn disparity_at(&self, distance_m: f64) -> [f64; 2] {
        [
            self.fx_px * self.baseline_m[0] / distance_m,
            self.fx_px * self.baseline_m[1] / distance_m,
        ]
    }

    /// The distance a disparity meant on the training rigs (their middle baseline), metres.
    pub fn distance_at(&self, disparity_px: f64) -> f64 {
        self.fx_px * 0.5 * (self.baseline_m[0] + self.baseline_m[1]) / disparity_px
    }
}

/// The cross-check of an answer against the views' own disparities (check 10).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossCheck {
    /// The disparity the answer implies on the training rig, input pixels, `[min, max]` over
    /// the training baselines.
    pub implied_disparity_px: [f64; 2],
    /// Matched blocks whose disparity agrees with it.
    pub supporting_blocks: usize,
    /// Of them, those in the middle third of the view (where a rig aimed at the target sees it).
    pub central_supporting_blocks: usize,
    /// The median disparity of those in the middle third, input pixels: the target's own
    /// disparity by block matching (check 11 compares it with the implied one near an end).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub central_disparity_px: Option<f64>,
    /// The matched disparity nearest to it, input pixels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nearest_disparity_px: Option<f64>,
    /// The distance that nearest disparity means for the pair (training geometry, then the
    /// photo rig's baseline factor when one was given), metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nearest_distance_m: Option<f64>,
}

/// Which check decided a verdict (the numbered checks of the module comment).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Check {
    /// 1: the views are the same image.
    Identical,
    /// 1: view 2 is view 1's mirror image.
    Mirrored,
    /// 2: a view without texture.
    Texture,
    /// 3: the views do not match.
    Correspondence,
    /// 4: the views do not line up row by row.
    RowsDiffer,
    /// 5: negative parallax.
    NegativeParallax,
    /// 6: no parallax.
    NoParallax,
    /// 7: everything farther than the trained disparities.
    Farther,
    /// 7: everything nearer than the trained disparities.
    Nearer,
    /// 8: the network's pair check refuses the input.
    NotAPair,
    /// 9: few coherent matches.
    FewMatches,
    /// 9: many matches shift the wrong way.
    MixedParallax,
    /// 10: nothing moves by the disparity the answer implies.
    CrossCheck,
    /// 10: nothing in the middle of the view moves by it.
    AtTarget,
    /// 11: the answer or the input outside the training data.
    Domain,
    /// 12: the answer's interval is too wide.
    Interval,
    /// Every check passed.
    Passed,
}

impl Check {
    /// Whether this check, failing, refuses the answer (`no_answer`) rather than doubting it.
    pub fn refuses(self) -> bool {
        !matches!(
            self,
            Check::FewMatches
                | Check::MixedParallax
                | Check::CrossCheck
                | Check::AtTarget
                | Check::Domain
                | Check::Interval
                | Check::Passed
        )
    }

    /// The name in JSON and text.
    pub fn name(self) -> &'static str {
        match self {
            Check::Identical => "identical",
            Check::Mirrored => "mirrored",
            Check::Texture => "texture",
            Check::Correspondence => "correspondence",
            Check::RowsDiffer => "rows_differ",
            Check::NegativeParallax => "negative_parallax",
            Check::NoParallax => "no_parallax",
            Check::Farther => "farther",
            Check::Nearer => "nearer",
            Check::NotAPair => "not_a_pair",
            Check::FewMatches => "few_matches",
            Check::MixedParallax => "mixed_parallax",
            Check::CrossCheck => "cross_check",
            Check::AtTarget => "at_target",
            Check::Domain => "domain",
            Check::Interval => "interval",
            Check::Passed => "passed",
        }
    }
}

/// A verdict on one answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// `ok`, `uncertain` or `no_answer`.
    pub verdict: VerdictKind,
    /// The check that decided it.
    pub check: Check,
    /// Why, in words (for `ok`, what was checked).
    pub reason: String,
    /// What block matching found.
    pub stereo: StereoEvidence,
    /// The answer set against the views' disparities, when the run's geometry is known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cross_check: Option<CrossCheck>,
}

/// What a verdict is judged from besides the views.
#[derive(Debug, Clone, Copy)]
pub struct Answer<'a> {
    /// The network's distance before any baseline factor, metres.
    pub network_m: f64,
    /// The photo rig's baseline over the training rigs', when one was given.
    pub baseline_factor: Option<f64>,
    /// The run's training geometry, when known ([`TrainedGeometry::of`]).
    pub geometry: Option<TrainedGeometry>,
    /// Whether the run was trained on the parallel rig only (the sign of disparity is then
    /// known).
    pub parallel: bool,
    /// The domain warnings of the answer.
    pub warnings: &'a [Warning],
    /// The answer's stated interval as its upper end's distance above the answer (a
    /// fraction), for runs with an interval head.
    pub interval_half_width: Option<f64>,
    /// Whether the two photos are one file's contents (`predict` compares the files). A
    /// calibration giving each camera its own lens resamples view 1 alone, so the views the
    /// network sees then differ and would not show it.
    pub same_photo: bool,
    /// The pair check's score of the input, for runs with a pair-check head
    /// ([`crate::pair_check`]).
    pub pair_check: Option<PairScore>,
    /// How many times the network was shown the middle of the photos magnified, when it was
    /// (`predict`'s zoom for a target that moves too little at the photos' full view).
    pub zoom: Option<f64>,
    /// Whether check 1 asks if view 2 is view 1's mirror image: for inputs of unknown making
    /// (`predict`), which may be a photo and its flipped copy; not for a dataset's pairs
    /// (`eval`), two cameras' by their labels — a mirror-symmetric target before a featureless
    /// background is exactly its own mirror, and only the making tells the two apart.
    pub mirror_test: bool,
}

/// Metres in the user's rig: `m` on the training rig times the baseline factor.
fn metres(m: f64, factor: Option<f64>) -> String {
    match factor {
        Some(f) => format!("{:.2} m at this rig's baseline", m * f),
        None => format!("{m:.2} m"),
    }
}

/// Check 9: why the views' matches leave the answer `uncertain` — too few of them, or
/// shifting both ways —, if they do.
fn weak_matches(stereo: &StereoEvidence, answer: &Answer) -> Option<(Check, String)> {
    let [right_way, wrong_way] = stereo.shifts;
    if stereo.coherent < FEW_COHERENT {
        return Some((
            Check::FewMatches,
            format!(
                "only {} blocks match coherently between the views (at least {FEW_COHERENT} \
                 expected): they may show two different scenes",
                stereo.coherent
            ),
        ));
    }
    (answer.parallel && wrong_way >= MIN_COHERENT && 2 * wrong_way >= right_way).then(|| {
        (
            Check::MixedParallax,
            format!(
                "the views' matches shift both ways ({right_way} the right way, {wrong_way} the \
                 wrong way): repeating texture, or views swapped"
            ),
        )
    })
}

/// An `uncertain` verdict without a cross-check.
fn uncertain(check: Check, reason: String, stereo: StereoEvidence) -> Verdict {
    Verdict {
        verdict: VerdictKind::Uncertain,
        check,
        reason,
        stereo,
        cross_check: None,
    }
}

/// Judge one answer from the evidence of its views (the checks of the module comment).
pub fn judge(stereo: StereoEvidence, answer: &Answer) -> Verdict {
    let refusal = view_refusal(&stereo, answer)
        .or_else(|| {
            answer
                .geometry
                .and_then(|g| range_refusal(&stereo, &g, answer))
        })
        .or_else(|| answer.pair_check.and_then(pair_refusal));
    if let Some((check, reason)) = refusal {
        return Verdict {
            verdict: VerdictKind::NoAnswer,
            check,
            reason,
            stereo,
            cross_check: None,
        };
    }
    if let Some((check, reason)) = weak_matches(&stereo, answer) {
        return uncertain(check, reason, stereo);
    }
    let cross_check = answer.geometry.map(|g| cross_check(&stereo, &g, answer));
    if let (Some(g), Some(c)) = (answer.geometry, &cross_check)
        && !stereo.supported(c.supporting_blocks)
    {
        let implied = 0.5 * (c.implied_disparity_px[0] + c.implied_disparity_px[1]);
        let nearest = match c.nearest_disparity_px {
            Some(d) if d > 0.0 => format!(
                "; the nearest moves by {d:.1} px, {}",
                metres(g.distance_at(d), answer.baseline_factor)
            ),
            _ => String::new(),
        };
        return Verdict {
            verdict: VerdictKind::Uncertain,
            check: Check::CrossCheck,
            reason: format!(
                "nothing in view moves by the {implied:.1} px the answer implies{nearest}"
            ),
            stereo,
            cross_check,
        };
    }
    if let Some(c) = &cross_check
        && answer.parallel
        && stereo.central >= MIN_CENTRAL
        && c.central_supporting_blocks == 0
    {
        let implied = 0.5 * (c.implied_disparity_px[0] + c.implied_disparity_px[1]);
        let median = stereo.central_disparity_px.map_or(f64::NAN, |q| q[1]);
        return Verdict {
            verdict: VerdictKind::Uncertain,
            check: Check::AtTarget,
            reason: format!(
                "the middle of the view, where the rig aimed at the target, has {} block \
                 matches (median {median:.1} px) and none moves by the {implied:.1} px the \
                 answer implies: something else in view agrees with it, not the target",
                stereo.central
            ),
            stereo,
            cross_check,
        };
    }
    if let Some(reason) = cross_check
        .as_ref()
        .and_then(|c| zoomed_target_doubt(&stereo, c, answer))
    {
        return Verdict {
            verdict: VerdictKind::Uncertain,
            check: Check::AtTarget,
            reason,
            stereo,
            cross_check,
        };
    }
    let doubts = domain_doubts(answer, cross_check.as_ref());
    if !doubts.is_empty() {
        return Verdict {
            verdict: VerdictKind::Uncertain,
            check: Check::Domain,
            reason: doubts.join("; "),
            stereo,
            cross_check,
        };
    }
    if let Some(w) = answer
        .interval_half_width
        .filter(|w| w.is_nan() || *w > MAX_OK_HALF_WIDTH)
    {
        return Verdict {
            verdict: VerdictKind::Uncertain,
            check: Check::Interval,
            reason: format!(
                "the network's own 90 % interval reaches {:.0} % above its answer (at most \
                 {:.0} % for ok): it cannot tell the distance that closely for this input",
                100.0 * w,
                100.0 * MAX_OK_HALF_WIDTH
            ),
            stereo,
            cross_check,
        };
    }
    let reason = match &cross_check {
        Some(c) => format!(
            "the views match ({} coherent block matches) and {} of them move by the disparity \
             the answer implies",
            stereo.coherent, c.supporting_blocks
        ),
        None => format!(
            "the views match ({} coherent block matches) with parallax; the run records no \
             training geometry to cross-check the answer with",
            stereo.coherent
        ),
    };
    Verdict {
        verdict: VerdictKind::Ok,
        check: Check::Passed,
        reason,
        stereo,
        cross_check,
    }
}

/// Check 10 after a zoom: why the magnified middle of the view, where the target is, does not
/// confirm the answer, if it does not.
fn zoomed_target_doubt(stereo: &StereoEvidence, c: &CrossCheck, answer: &Answer) -> Option<String> {
    let zoom = answer.zoom?;
    let implied = 0.5 * (c.implied_disparity_px[0] + c.implied_disparity_px[1]);
    let shown = format!(
        "the network was shown the middle of the photos magnified ×{zoom:.2}, where the rig \
         aimed at the target"
    );
    let median = match stereo.central_disparity_px {
        Some([_, median, _]) if stereo.central >= MIN_CENTRAL => median,
        _ => {
            return Some(format!(
                "{shown}, and the middle of that view has {} block matches (at least \
                 {MIN_CENTRAL} needed): nothing there confirms that the answer is the target's",
                stereo.central
            ));
        }
    };
    // Fails for NaN too.
    let agrees = (median - implied).abs() <= END_DISAGREEMENT * implied;
    (!agrees).then(|| {
        format!(
            "{shown}, and its middle moves by {median:.1} px (median of {} block matches), {:.1} \
             % off the {implied:.1} px the answer implies (at most {:.0} % for ok)",
            stereo.central,
            100.0 * (median / implied - 1.0).abs(),
            100.0 * END_DISAGREEMENT
        )
    })
}

/// Checks 1–6: why the views themselves have no answer, if they have none.
fn view_refusal(stereo: &StereoEvidence, answer: &Answer) -> Option<(Check, String)> {
    if answer.same_photo || stereo.max_difference <= f64::from(IDENTICAL) {
        return Some((
            Check::Identical,
            "the two views are the same image: without parallax the target is infinitely far \
             away, or one photo was given twice"
                .into(),
        ));
    }
    if let Some([direct, mirrored]) = stereo.shifted_difference.filter(|_| answer.mirror_test)
        && mirrored <= MIRRORED
        && mirrored < MIRROR_RATIO * direct
    {
        return Some((
            Check::Mirrored,
            format!(
                "view 2 is view 1's mirror image (left and right exchanged: mirrored, view 1 \
                 differs from it by {:.1} grey levels on average, as given by {:.1}): a photo \
                 and its flipped copy are taken from one place and show no distance",
                255.0 * mirrored,
                255.0 * direct
            ),
        ));
    }
    if let Some(view) = (0..2).find(|&v| stereo.textured[v] < MIN_TEXTURED) {
        return Some((
            Check::Texture,
            format!(
                "view {} has almost no texture ({:.0} % of its blocks; at least {:.0} % needed): \
                 a black, white, saturated or featureless frame shows nothing to measure",
                view + 1,
                100.0 * stereo.textured[view],
                100.0 * MIN_TEXTURED
            ),
        ));
    }
    if stereo.coherent < MIN_COHERENT {
        return Some((
            Check::Correspondence,
            format!(
                "the views do not show the same scene: {} of view 1's blocks have a clear, \
                 coherent match along the same rows of view 2 (at least {MIN_COHERENT} needed) — \
                 noise, two different scenes, or photos that are not a rectified pair",
                stereo.coherent
            ),
        ));
    }
    if let Some(alignment) = stereo
        .row_alignment
        .filter(|&a| answer.parallel && (a.is_nan() || a < MIN_ROW_ALIGNMENT))
    {
        return Some((
            Check::RowsDiffer,
            format!(
                "the views do not line up row by row: their edges across the view correlate \
                 {alignment:.2} between the views (at least {MIN_ROW_ALIGNMENT:.2} for a \
                 rectified pair) — two different scenes, one scene from two unrelated \
                 viewpoints, or photos that are not a rectified pair"
            ),
        ));
    }
    let [right_way, wrong_way] = stereo.shifts;
    if answer.parallel && wrong_way >= MIN_COHERENT && wrong_way >= SWAP_RATIO * right_way {
        return Some((
            Check::NegativeParallax,
            format!(
                "negative parallax: {wrong_way} matches shift the wrong way and {right_way} the \
                 right way, so camera 2 stood to the left of camera 1 — the views are swapped, \
                 or the rig the other way round"
            ),
        ));
    }
    (stereo.unshifted() >= 0.9).then(|| {
        (
            Check::NoParallax,
            format!(
                "no parallax: {:.0} % of the matches move by less than {NO_SHIFT_PX} px, so \
                 everything in view is too far away for this baseline",
                100.0 * stereo.unshifted()
            ),
        )
    })
}

/// Check 7: why the views lie outside the disparities the network was trained on, if they do.
fn range_refusal(
    stereo: &StereoEvidence,
    g: &TrainedGeometry,
    answer: &Answer,
) -> Option<(Check, String)> {
    let [d_lo, d_hi] = g.disparity_range_px();
    let [z_lo, z_hi] = g.distance_m;
    let trained = format!(
        "the network tells {d_lo:.1}–{d_hi:.1} px: {} to {}",
        metres(z_lo, answer.baseline_factor),
        metres(z_hi, answer.baseline_factor)
    );
    let median = stereo.disparity_px.map_or(0.0, |q| q[1]);
    let far_edge = d_lo * (1.0 - TOLERANCE) - SLACK_PX;
    if !stereo.supported(stereo.count_within(far_edge, f64::INFINITY)) {
        return Some((
            Check::Farther,
            format!(
                "everything in view is farther than the network can tell: no match moves by \
                 {far_edge:.1} px or more (median {median:.1} px); {trained}"
            ),
        ));
    }
    let near_edge = d_hi * (1.0 + TOLERANCE) + SLACK_PX;
    (!stereo.supported(stereo.count_within(NO_SHIFT_PX, near_edge))).then(|| {
        (
            Check::Nearer,
            format!(
                "everything in view is nearer than the network can tell: every match moves by \
                 more than {near_edge:.1} px (median {median:.1} px); {trained}"
            ),
        )
    })
}

/// Check 8: why the network's pair check refuses the input, if it does.
fn pair_refusal(check: PairScore) -> Option<(Check, String)> {
    check.refused().then(|| {
        (
            Check::NotAPair,
            format!(
                "the network does not recognise these views as a pair it can answer: its pair \
                 check scores them {:.1}, below {:.1}, where one in a hundred held-out pairs of \
                 its training recipe falls — views swapped, of two scenes, or unlike anything \
                 it was trained on",
                check.score, check.threshold
            ),
        )
    })
}

/// Check 10's numbers: the disparity `network_m` implies on the training rig and the matches
/// that agree with it.
fn cross_check(stereo: &StereoEvidence, g: &TrainedGeometry, answer: &Answer) -> CrossCheck {
    let implied = g.disparity_at(answer.network_m);
    let nearest = stereo.nearest(0.5 * (implied[0] + implied[1]));
    // A fixed ±15 %, not the answer's own interval: at the network's 128-px width the block
    // matches are too coarse to judge an answer at its ±3 % (tried: on the training family's
    // new rooms 70 more answers per 1 000 turned `uncertain`, and they were 2.3 % off on
    // average; docs/lab-notes/intervals.md). Answers whose interval is wider than ±10 % are
    // `uncertain` anyway (check 12).
    let (lo, hi) = (
        implied[0] * (1.0 - TOLERANCE) - SLACK_PX,
        implied[1] * (1.0 + TOLERANCE) + SLACK_PX,
    );
    let baseline_factor = answer.baseline_factor;
    let central = stereo.central_within(lo, hi);
    CrossCheck {
        implied_disparity_px: implied,
        supporting_blocks: stereo.count_within(lo, hi),
        central_supporting_blocks: central.len(),
        central_disparity_px: central.get(central.len() / 2).copied(),
        nearest_disparity_px: nearest,
        nearest_distance_m: nearest
            .filter(|&d| d > 0.0)
            .map(|d| g.distance_at(d) * baseline_factor.unwrap_or(1.0)),
    }
}

/// Check 11: what about the answer or the input lies outside or at the edge of the training
/// data.
fn domain_doubts(answer: &Answer, cross_check: Option<&CrossCheck>) -> Vec<String> {
    let mut doubts: Vec<String> = answer
        .warnings
        .iter()
        .filter(|w| {
            matches!(
                w.kind,
                "outside_training_range" | "aspect" | "intrinsics" | "camera_unknown" | "baseline"
            )
        })
        .map(|w| w.message.clone())
        .collect();
    if let Some(g) = answer.geometry {
        let [lo, hi] = g.distance_m;
        let m = answer.network_m;
        if (lo..=lo * (1.0 + EDGE)).contains(&m) || (hi * (1.0 - EDGE)..=hi).contains(&m) {
            doubts.push(format!(
                "the answer {} is near an end of the distances the network was trained on \
                 ({} to {}): a target beyond that end gets an answer like it",
                metres(m, answer.baseline_factor),
                metres(lo, answer.baseline_factor),
                metres(hi, answer.baseline_factor)
            ));
        } else if let Some(doubt) = cross_check.and_then(|c| beyond_an_end(answer, &g, c)) {
            doubts.push(doubt);
        }
    }
    doubts
}

/// Check 11 within [`END_BAND`] of an end: whether the target's own block matches put it
/// beyond the answer, towards that end, by more than [`END_DISAGREEMENT`] — a target beyond
/// the end answered inside it.
fn beyond_an_end(answer: &Answer, g: &TrainedGeometry, c: &CrossCheck) -> Option<String> {
    let [lo, hi] = g.distance_m;
    let m = answer.network_m;
    let target = c.central_disparity_px?;
    let implied = 0.5 * (c.implied_disparity_px[0] + c.implied_disparity_px[1]);
    let off = (target - implied) / implied;
    let (end, which, way) = if m >= hi * (1.0 - END_BAND) && off < -END_DISAGREEMENT {
        (hi, "far", "less")
    } else if m <= lo * (1.0 + END_BAND) && off > END_DISAGREEMENT {
        (lo, "near", "more")
    } else {
        return None;
    };
    Some(format!(
        "the answer {} is within {:.0} % of the {which} end of the distances the network was \
         trained on ({}), and the block matches at the target move by {target:.1} px, {:.0} % \
         {way} than the {implied:.1} px it implies: the target may lie beyond that end, where \
         the network's answers pile up inside it",
        metres(m, answer.baseline_factor),
        100.0 * END_BAND,
        metres(end, answer.baseline_factor),
        100.0 * off.abs()
    ))
}

#[cfg(test)]
mod tests;
