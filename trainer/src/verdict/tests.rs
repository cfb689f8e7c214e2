//! The verdict checks on synthetic stereo pairs whose disparities are exact: textured layers,
//! each shifted by its own disparity between the views.

use super::*;

const W: usize = 128;
const H: usize = 96;

use crate::test_support::value_noise as texture;

/// A layer: its disparity (px), the columns of view 1 it covers, its texture's seed.
struct Layer {
    disparity: f32,
    columns: std::ops::Range<f32>,
    seed: u64,
}

/// Both views of layers (nearest first wins): view 1 sees a layer's point at `x₁`, view 2 at
/// `x₂ = x₁ − d`.
fn render(layers: &[Layer]) -> [Plane; 2] {
    let view = |second: bool| {
        let mut data = Vec::with_capacity(W * H);
        for y in 0..H {
            for x in 0..W {
                let mut best: Option<(&Layer, f32)> = None;
                for l in layers {
                    let x1 = x as f32 + if second { l.disparity } else { 0.0 };
                    if l.columns.contains(&x1)
                        && best.is_none_or(|(b, _)| l.disparity > b.disparity)
                    {
                        best = Some((l, x1));
                    }
                }
                data.push(best.map_or(0.5, |(l, x1)| texture(l.seed, x1, y as f32)));
            }
        }
        Plane {
            width: W,
            height: H,
            data,
        }
    };
    [view(false), view(true)]
}

/// A textured wall (6 px) with a box in the middle third moving by `box_px`.
fn wall_and_box(box_px: f32) -> [Plane; 2] {
    render(&[
        Layer {
            disparity: 6.0,
            columns: -1000.0..1000.0,
            seed: 1,
        },
        Layer {
            disparity: box_px,
            columns: 40.0..84.0,
            seed: 2,
        },
    ])
}

/// A far textured wall (6 px) with a near box (30 px) in front of its middle.
fn room() -> [Plane; 2] {
    wall_and_box(30.0)
}

/// A run trained on the parallel rig: fx 100 px at this width, 1 m, targets 1.5–8.7 m
/// (disparities 11.5–66.7 px).
fn geometry() -> TrainedGeometry {
    TrainedGeometry {
        fx_px: 100.0,
        baseline_m: [1.0, 1.0],
        distance_m: [1.5, 8.7],
    }
}

fn answer(network_m: f64) -> Answer<'static> {
    Answer {
        network_m,
        baseline_factor: None,
        geometry: Some(geometry()),
        parallel: true,
        warnings: &[],
        interval_half_width: None,
        same_photo: false,
        pair_check: None,
        zoom: None,
        mirror_test: true,
    }
}

fn judged(views: &[Plane; 2], network_m: f64) -> Verdict {
    judge(
        StereoEvidence::measure(&views[0], &views[1]),
        &answer(network_m),
    )
}

fn assert_no_answer(v: &Verdict, words: &str) {
    assert_eq!(v.verdict, VerdictKind::NoAnswer, "{v:?}");
    assert!(v.reason.contains(words), "{}", v.reason);
}

#[test]
fn a_normal_pair_with_a_consistent_answer_is_ok() {
    // The box at 30 px is 100/30 = 3.33 m away.
    let v = judged(&room(), 3.3);
    assert_eq!(v.verdict, VerdictKind::Ok, "{v:?}");
    let c = v.cross_check.as_ref().unwrap();
    assert!(c.supporting_blocks >= 10, "{c:?}");
    let nearest = c.nearest_distance_m.unwrap();
    assert!((nearest - 3.333).abs() < 0.1, "{nearest}");
    let [right_way, wrong_way] = v.stereo.shifts;
    assert!(
        right_way > 200 && wrong_way * 50 < right_way,
        "{:?}",
        v.stereo
    );
}

#[test]
fn an_answer_nothing_in_view_supports_is_uncertain() {
    // 7 m implies 14.3 px; the views move by 6 and 30 px only.
    let v = judged(&room(), 7.0);
    assert_eq!(v.verdict, VerdictKind::Uncertain, "{v:?}");
    assert!(v.reason.contains("14.3 px"), "{}", v.reason);
    assert_eq!(v.cross_check.unwrap().supporting_blocks, 0);
}

#[test]
fn an_answer_only_the_edges_of_the_view_support_is_uncertain_at_the_target() {
    // The middle shows a target at 14 px (7.1 m) before a wall (6 px); a near pillar at the
    // right edge moves 30 px (both views see it). An answer of 3.3 m implies 30 px: the pillar agrees, the middle
    // does not. The target's own 7.1 m passes.
    let views = render(&[
        Layer {
            disparity: 6.0,
            columns: -1000.0..1000.0,
            seed: 1,
        },
        Layer {
            disparity: 14.0,
            columns: 50.0..80.0,
            seed: 3,
        },
        Layer {
            disparity: 30.0,
            columns: 96.0..128.0,
            seed: 4,
        },
    ]);
    let v = judged(&views, 3.3);
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Uncertain, Check::AtTarget),
        "{v:?}"
    );
    let c = v.cross_check.as_ref().unwrap();
    assert!(
        c.supporting_blocks >= 2 && c.central_supporting_blocks == 0,
        "{c:?}"
    );
    assert!(v.stereo.central >= MIN_CENTRAL, "{:?}", v.stereo);
    let v = judged(&views, 100.0 / 14.0);
    assert_eq!(v.verdict, VerdictKind::Ok, "{v:?}");
    assert!(v.cross_check.unwrap().central_supporting_blocks >= 2);
}

#[test]
fn views_whose_matches_shift_both_ways_are_uncertain() {
    // The left half of view 2 from the pair, the right half from the swapped pair.
    let [a, b] = room();
    let mut first = a.clone();
    let mut second = b.clone();
    for y in 0..H {
        for x in W / 2..W {
            first.data[y * W + x] = b.data[y * W + x];
            second.data[y * W + x] = a.data[y * W + x];
        }
    }
    let v = judged(&[first, second], 3.3);
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Uncertain, Check::MixedParallax),
        "{v:?}"
    );
}

#[test]
fn views_with_only_a_few_matches_are_uncertain() {
    // Four coherent matches at the disparity the answer implies, on textured views: enough to
    // show a scene, too few to rule out two.
    let disparities = vec![29.9, 30.0, 30.1, 30.2];
    let stereo = StereoEvidence {
        blocks: 682,
        textured: [0.5, 0.5],
        matched: 40,
        coherent: disparities.len(),
        disparity_px: Some([29.9, 30.0, 30.2]),
        shifts: [4, 0],
        max_difference: 0.5,
        central: 0,
        central_disparity_px: None,
        shifted_difference: None,
        row_alignment: Some(0.9),
        disparities,
        central_disparities: Vec::new(),
    };
    let v = judge(stereo, &answer(3.3));
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Uncertain, Check::FewMatches),
        "{v:?}"
    );
    assert!(v.reason.contains("only 4 blocks"), "{}", v.reason);
}

#[test]
fn identical_views_have_no_answer() {
    let [a, _] = room();
    assert_no_answer(&judged(&[a.clone(), a], 3.0), "same image");
}

#[test]
fn swapped_views_have_no_answer() {
    let [a, b] = room();
    assert_no_answer(&judged(&[b, a], 3.0), "negative parallax");
}

#[test]
fn black_white_and_flat_frames_have_no_answer() {
    for value in [0.0, 1.0, 0.4] {
        let flat = Plane {
            width: W,
            height: H,
            data: vec![value; W * H],
        };
        // Both flat, and one flat beside a textured view.
        assert_no_answer(&judged(&[flat.clone(), flat.clone()], 3.0), "same image");
        let [a, _] = room();
        assert_no_answer(&judged(&[a, flat], 3.0), "no texture");
    }
    // Black and white: different, but neither has texture.
    let black = Plane {
        width: W,
        height: H,
        data: vec![0.0; W * H],
    };
    let white = Plane {
        data: vec![1.0; W * H],
        ..black.clone()
    };
    assert_no_answer(&judged(&[black, white], 3.0), "no texture");
}

#[test]
fn noise_frames_have_no_answer() {
    let noise = |seed: u64| Plane {
        width: W,
        height: H,
        data: (0..W * H)
            .map(|i| (dataset::splitmix64(seed ^ i as u64) >> 40) as f32 / 16_777_216.0)
            .collect(),
    };
    assert_no_answer(
        &judged(&[noise(1), noise(2)], 3.0),
        "do not show the same scene",
    );
}

#[test]
fn views_of_two_scenes_have_no_answer() {
    let [a, _] = room();
    let [_, other] = render(&[
        Layer {
            disparity: 10.0,
            columns: -1000.0..1000.0,
            seed: 7,
        },
        Layer {
            disparity: 40.0,
            columns: 20.0..60.0,
            seed: 8,
        },
    ]);
    assert_no_answer(&judged(&[a, other], 3.0), "do not show the same scene");
}

#[test]
fn views_that_do_not_line_up_row_by_row_have_no_answer() {
    // View 2 of the room from a camera a step nearer as well: its rows spread 20 % from the
    // middle one. The blocks near the middle still match along their rows, but the edges
    // across the view lie in other rows.
    let [a, b] = room();
    let mut nearer = b.clone();
    for y in 0..H {
        let from = (H as f32 / 2.0 + (y as f32 - H as f32 / 2.0) / 1.2).round() as usize;
        nearer.data[y * W..(y + 1) * W].copy_from_slice(&b.data[from * W..(from + 1) * W]);
    }
    let stereo = StereoEvidence::measure(&a, &nearer);
    let v = judge(stereo.clone(), &answer(3.3));
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::NoAnswer, Check::RowsDiffer),
        "{v:?}"
    );
    assert!(
        v.reason.contains("do not line up row by row"),
        "{}",
        v.reason
    );
    // The pair itself lines up; a run trained on converged rigs (whose rows do not line up
    // away from the middle) does not ask.
    let aligned = StereoEvidence::measure(&a, &b).row_alignment;
    assert!(
        aligned.is_some_and(|r| r > 2.0 * MIN_ROW_ALIGNMENT),
        "{aligned:?}"
    );
    let converged = Answer {
        parallel: false,
        ..answer(3.3)
    };
    assert_ne!(judge(stereo, &converged).check, Check::RowsDiffer);
}

#[test]
fn views_without_parallax_have_no_answer() {
    // The same scene twice with a grey-level offset: different images, zero shift.
    let [a, _] = room();
    let mut b = a.clone();
    b.data.iter_mut().for_each(|v| *v = (*v + 0.03).min(1.0));
    assert_no_answer(&judged(&[a, b], 3.0), "no parallax");
}

#[test]
fn a_scene_beyond_the_trained_disparities_has_no_answer() {
    // Everything moves 6–8 px; the network tells 11.5 px and more (8.7 m at most).
    let far = wall_and_box(8.0);
    let v = judged(&far, 8.5);
    assert_no_answer(&v, "farther than the network can tell");
    // An answer near an end of the trained distances, for a scene that moves by it, is
    // uncertain: a target beyond the end would get the same answer.
    let with_far_box = wall_and_box(12.2);
    let v = judged(&with_far_box, 8.2);
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Uncertain, Check::Domain),
        "{v:?}"
    );
    assert!(v.reason.contains("near an end"), "{}", v.reason);
    assert!(v.reason.contains("1.50 m to 8.70 m"), "{}", v.reason);
    // With a 0.2 m rig the reason speaks of that rig's metres.
    let small_rig = Answer {
        baseline_factor: Some(0.2),
        ..answer(8.5)
    };
    let v = judge(StereoEvidence::measure(&far[0], &far[1]), &small_rig);
    assert!(
        v.reason.contains("1.74 m at this rig's baseline"),
        "{}",
        v.reason
    );
}

#[test]
fn an_answer_near_the_far_end_for_a_target_beyond_it_is_uncertain() {
    // 7.2 m is within 20 % of the far end (8.7 m) and implies 13.9 px. A box moving by 12.2 px
    // (8.2 m) still supports it within check 10's ±15 %, but lies 12 % farther: uncertain.
    let v = judged(&wall_and_box(12.2), 7.2);
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Uncertain, Check::Domain),
        "{v:?}"
    );
    assert!(
        v.reason.contains("within 20 % of the far end"),
        "{}",
        v.reason
    );
    assert!(
        v.reason.contains("12 % less than the 13.9 px"),
        "{}",
        v.reason
    );
    let target = v.cross_check.as_ref().and_then(|c| c.central_disparity_px);
    assert!(target.is_some_and(|d| (d - 12.2).abs() < 0.3), "{target:?}");
    // The same box answered for what it is, and the answer away from the ends, are ok.
    assert_eq!(judged(&wall_and_box(13.9), 7.2).verdict, VerdictKind::Ok);
    assert_eq!(judged(&wall_and_box(20.0), 5.4).verdict, VerdictKind::Ok);
    // Near the near end (1.7 m implies 58.8 px) a box moving 12 % more is nearer than it.
    let v = judged(&wall_and_box(66.0), 1.7);
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Uncertain, Check::Domain),
        "{v:?}"
    );
    assert!(v.reason.contains("of the near end"), "{}", v.reason);
    assert_eq!(judged(&wall_and_box(58.8), 1.7).verdict, VerdictKind::Ok);
}

#[test]
fn a_scene_nearer_than_the_trained_disparities_has_no_answer() {
    let near = render(&[Layer {
        disparity: 90.0,
        columns: -1000.0..1000.0,
        seed: 3,
    }]);
    assert_no_answer(&judged(&near, 1.5), "nearer than the network can tell");
}

#[test]
fn without_a_training_geometry_only_the_view_checks_run() {
    let plain = Answer {
        geometry: None,
        ..answer(7.0)
    };
    let [a, b] = room();
    let v = judge(StereoEvidence::measure(&a, &b), &plain);
    assert_eq!(v.verdict, VerdictKind::Ok, "{v:?}");
    assert!(v.cross_check.is_none());
    let v = judge(StereoEvidence::measure(&b, &a), &plain);
    assert_eq!(v.verdict, VerdictKind::NoAnswer);
}

#[test]
fn the_views_of_a_combined_input_are_split_back() {
    let prep = PrepConfig::default();
    let (a, b) = (vec![0.25f32; 6], vec![0.75f32; 6]);
    // Side by side, grey: rows of [view 1 | view 2].
    let mut x = Vec::new();
    for y in 0..2 {
        x.extend_from_slice(&a[y * 3..y * 3 + 3]);
        x.extend_from_slice(&b[y * 3..y * 3 + 3]);
    }
    let [p, q] = views_of_input(&x, [1, 2, 6], &prep);
    assert_eq!((p.width, p.height, &p.data, &q.data), (3, 2, &a, &b));
    // Channels, colour: view 1's three planes, then view 2's; grey is their mean.
    let prep = PrepConfig {
        layout: Layout::Channels,
        ..prep
    };
    let x: Vec<f32> = [0.1, 0.2, 0.6, 0.3, 0.3, 0.9]
        .iter()
        .flat_map(|&v| [v; 4])
        .collect();
    let [p, q] = views_of_input(&x, [6, 2, 2], &prep);
    assert!(p.data.iter().all(|v| (v - 0.3).abs() < 1e-6), "{p:?}");
    assert!(q.data.iter().all(|v| (v - 0.5).abs() < 1e-6), "{q:?}");
}

#[test]
fn an_answer_whose_interval_is_too_wide_is_uncertain() {
    let [a, b] = room();
    let with = |w: f64| {
        let answer = Answer {
            interval_half_width: Some(w),
            ..answer(3.3)
        };
        judge(StereoEvidence::measure(&a, &b), &answer)
    };
    // ±4 %: every check passes.
    let v = with(0.04);
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Ok, Check::Passed),
        "{v:?}"
    );
    // Just beyond ±10 %: the network itself cannot tell it that closely.
    let v = with(MAX_OK_HALF_WIDTH + 1e-9);
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Uncertain, Check::Interval),
        "{v:?}"
    );
    assert!(
        v.reason.contains("90 % interval reaches 10 %"),
        "{}",
        v.reason
    );
    // Not a number: no interval to trust either.
    assert_eq!(with(f64::NAN).check, Check::Interval);
    // A refusal still comes first: the same views twice have no answer whatever the interval.
    let same = judge(
        StereoEvidence::measure(&a, &a),
        &Answer {
            interval_half_width: Some(0.04),
            ..answer(3.3)
        },
    );
    assert_eq!(same.verdict, VerdictKind::NoAnswer);
}

#[test]
fn one_photo_given_twice_has_no_answer_even_when_its_views_differ() {
    // A normal pair's views, but the caller found the two files the same.
    let [a, b] = room();
    let answer = Answer {
        same_photo: true,
        ..answer(3.3)
    };
    let v = judge(StereoEvidence::measure(&a, &b), &answer);
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::NoAnswer, Check::Identical),
        "{v:?}"
    );
}

#[test]
fn a_pair_the_pair_check_refuses_has_no_answer_and_one_it_passes_stays_ok() {
    use crate::pair_check::PairScore;
    let [a, b] = room();
    let scored = |score: f64| Answer {
        pair_check: Some(PairScore {
            score,
            threshold: -1.5,
        }),
        ..answer(3.3)
    };
    let v = judge(StereoEvidence::measure(&a, &b), &scored(-2.0));
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::NoAnswer, Check::NotAPair),
        "{v:?}"
    );
    assert!(v.reason.contains("-2.0, below -1.5"), "{}", v.reason);
    let v = judge(StereoEvidence::measure(&a, &b), &scored(0.5));
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Ok, Check::Passed),
        "{v:?}"
    );
    // A classical refusal keeps its own reason: identical views are refused as such.
    let v = judge(StereoEvidence::measure(&a, &a), &scored(-2.0));
    assert_eq!(v.check, Check::Identical);
}

#[test]
fn view_1_with_its_mirror_image_has_no_answer_though_a_symmetric_target_matches() {
    // A wall at 6 px and, in front of it, a box mirror-symmetric about its centre at 30 px
    // (3.33 m for the run's 100 px, 1 m rig), placed as a parallel rig aimed at it sees it:
    // half its disparity right of the middle in view 1. Mirroring view 1 then puts the box
    // where view 2 has it.
    let centre = (W as f32 - 1.0) / 2.0 + 15.0;
    let view = |shift: f32| {
        Plane::from_fn(W, H, |x, y| {
            let x1 = x as f32 + shift;
            if (x1 - centre).abs() < 22.0 {
                texture(2, (x1 - centre).abs(), y as f32)
            } else {
                texture(1, x as f32 + shift / 5.0, y as f32)
            }
        })
    };
    let (first, second) = (view(0.0), view(30.0));
    let mirror = Plane::from_fn(W, H, |x, y| first.data[y * W + W - 1 - x]);
    let v = judged(&[first.clone(), mirror.clone()], 3.3);
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::NoAnswer, Check::Mirrored),
        "{v:?}"
    );
    assert!(v.reason.contains("mirror image"), "{}", v.reason);
    let [direct, mirrored] = v.stereo.shifted_difference.unwrap();
    assert!(mirrored < 1e-6 && direct > 0.05, "{direct} {mirrored}");
    // Without the mirror test (`eval`'s dataset pairs) the box alone passes every check: it
    // moves by the 30 px the answer implies.
    let dataset_pair = Answer {
        mirror_test: false,
        ..answer(3.3)
    };
    let v = judge(StereoEvidence::measure(&first, &mirror), &dataset_pair);
    assert_eq!(v.verdict, VerdictKind::Ok, "{v:?}");
    // The true pair is no mirror: its mirrored difference is far above the ratio's.
    let pair = judged(&[first, second], 3.3);
    assert_eq!(pair.verdict, VerdictKind::Ok, "{pair:?}");
    let [direct, mirrored] = pair.stereo.shifted_difference.unwrap();
    assert!(
        mirrored > 3.0 * MIRROR_RATIO * direct,
        "{direct} {mirrored}"
    );
}

#[test]
fn after_a_zoom_the_middle_of_the_view_must_confirm_the_answer_closely() {
    let zoomed = |network_m: f64| Answer {
        zoom: Some(3.0),
        ..answer(network_m)
    };
    let judge_with =
        |views: &[Plane; 2], a: &Answer| judge(StereoEvidence::measure(&views[0], &views[1]), a);
    // The box in the middle moves by 30 px: 3.33 m. Answered 3.33 m, zoomed or not: ok.
    let views = room();
    assert_eq!(judge_with(&views, &zoomed(3.33)).verdict, VerdictKind::Ok);
    // Answered 3.05 m (32.8 px, 9 % more than the box moves): within the cross-check's
    // tolerance, but not within the 8 % a zoomed target must meet.
    assert_eq!(judged(&views, 3.05).verdict, VerdictKind::Ok);
    let v = judge_with(&views, &zoomed(3.05));
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Uncertain, Check::AtTarget),
        "{v:?}"
    );
    assert!(
        v.reason.contains("magnified ×3.00") && v.reason.contains("% off"),
        "{}",
        v.reason
    );
    // A featureless middle (the wall behind, at 15 px, matches; the middle third does not):
    // nothing there says the answer is the target's.
    let [mut first, mut second] = render(&[Layer {
        disparity: 15.0,
        columns: -1000.0..1000.0,
        seed: 1,
    }]);
    for plane in [&mut first, &mut second] {
        for y in 0..H {
            plane.data[y * W + 40..y * W + 88].fill(0.5);
        }
    }
    let flat = [first, second];
    assert_eq!(judged(&flat, 100.0 / 15.0).verdict, VerdictKind::Ok);
    let v = judge_with(&flat, &zoomed(100.0 / 15.0));
    assert_eq!(
        (v.verdict, v.check),
        (VerdictKind::Uncertain, Check::AtTarget),
        "{v:?}"
    );
    assert!(v.reason.contains("nothing there confirms"), "{}", v.reason);
}
