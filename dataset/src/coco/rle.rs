//! Instance masks of one id map in COCO's run-length encoding, with the area and box
//! pycocotools computes from them (`maskUtils.encode`, `area`, `toBbox`).
//!
//! COCO runs go down the columns (column-major, Fortran order), alternate background and
//! object starting with background (a first run of 0 when the object owns pixel (0, 0)), and
//! add up to width × height. The compressed string is `maskApi.c`'s `rleToString`.

/// An instance-id map as written in `ids/*.png`: row-major, 0 = background.
#[derive(Debug, Clone, Copy)]
pub struct IdMap<'a> {
    ids: &'a [u16],
    width: u32,
    height: u32,
}

impl<'a> IdMap<'a> {
    /// `ids` must hold exactly `width × height` values.
    pub fn new(ids: &'a [u16], width: u32, height: u32) -> Result<Self, String> {
        let expected = u64::from(width) * u64::from(height);
        if ids.len() as u64 != expected {
            return Err(format!(
                "{} ids for a {width}×{height} image (expected {expected})",
                ids.len()
            ));
        }
        Ok(Self { ids, width, height })
    }

    /// Every instance with at least one pixel, by ascending id (id 0, the background, is none).
    pub fn instances(&self) -> Vec<InstanceMask> {
        let (w, h) = (self.width as usize, self.height as usize);
        let total = (w * h) as u64;
        let top = self.ids.iter().copied().max().unwrap_or(0) as usize;
        let mut open: Vec<Option<Runs>> = vec![None; top + 1];
        // One pass down the columns, closing a run wherever the id changes.
        let mut current = (0u16, 0u64);
        let mut at = 0u64;
        for x in 0..w {
            for y in 0..h {
                let id = self.ids[y * w + x];
                if id != current.0 {
                    close(&mut open, current, at, h as u64);
                    current = (id, at);
                }
                at += 1;
            }
        }
        close(&mut open, current, at, h as u64);
        open.into_iter()
            .enumerate()
            .skip(1)
            .filter_map(|(id, runs)| Some(runs?.finish(id as u16, total)))
            .collect()
    }
}

/// One instance's mask in a view.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InstanceMask {
    /// Instance id in the id map.
    pub id: u16,
    /// Uncompressed COCO RLE counts.
    pub counts: Vec<u32>,
    /// Pixels of the object.
    pub area: u64,
    /// `[x, y, width, height]` in pixels: the first and last columns and rows holding a pixel,
    /// as `toBbox` gives them (width = last − first + 1).
    pub bbox: [u32; 4],
}

/// An instance's runs while the pass is under way.
#[derive(Debug, Clone)]
struct Runs {
    counts: Vec<u32>,
    /// Column-major position just past its last object run.
    end: u64,
    area: u64,
    x: [u64; 2],
    y: [u64; 2],
}

impl Runs {
    fn finish(mut self, id: u16, total: u64) -> InstanceMask {
        if self.end < total {
            self.counts.push((total - self.end) as u32);
        }
        InstanceMask {
            id,
            counts: self.counts,
            area: self.area,
            bbox: [
                self.x[0] as u32,
                self.y[0] as u32,
                (self.x[1] - self.x[0] + 1) as u32,
                (self.y[1] - self.y[0] + 1) as u32,
            ],
        }
    }
}

/// Record the run of `id` from `start` up to `end` (column-major positions, columns of
/// `height` pixels).
fn close(open: &mut [Option<Runs>], (id, start): (u16, u64), end: u64, height: u64) {
    if id == 0 || end <= start {
        return;
    }
    let (first, last) = (start, end - 1);
    let (x0, x1) = (first / height, last / height);
    // A run over a column boundary covers that column's top and the previous one's bottom.
    let (y0, y1) = if x0 == x1 {
        (first % height, last % height)
    } else {
        (0, height - 1)
    };
    let slot = &mut open[usize::from(id)];
    let runs = slot.get_or_insert_with(|| Runs {
        counts: Vec::new(),
        end: 0,
        area: 0,
        x: [x0, x1],
        y: [y0, y1],
    });
    runs.counts.push((start - runs.end) as u32);
    runs.counts.push((end - start) as u32);
    runs.end = end;
    runs.area += end - start;
    runs.x = [runs.x[0].min(x0), runs.x[1].max(x1)];
    runs.y = [runs.y[0].min(y0), runs.y[1].max(y1)];
}

/// COCO's compressed RLE string of `counts` (`rleToString`: each count, minus the one two
/// before it from the fourth on, in 5-bit groups of a LEB128-like code as characters 48–111).
pub fn compress(counts: &[u32]) -> String {
    let mut out = String::new();
    for (i, &count) in counts.iter().enumerate() {
        let mut x = i64::from(count);
        if i > 2 {
            x -= i64::from(counts[i - 2]);
        }
        loop {
            let mut c = (x & 0x1f) as u8;
            x >>= 5;
            let more = if c & 0x10 != 0 { x != -1 } else { x != 0 };
            if more {
                c |= 0x20;
            }
            out.push(char::from(c + 48));
            if !more {
                break;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 37 × 23 map: a disc, a block in the top-right corner, one bottom-left pixel, stripes.
    fn shapes() -> Vec<u16> {
        let (w, h) = (37i32, 23i32);
        let mut ids = Vec::new();
        for y in 0..h {
            for x in 0..w {
                ids.push(if (x - 10).pow(2) + (y - 10).pow(2) <= 49 {
                    1
                } else if x >= 20 && y < 5 {
                    2
                } else if x % 3 == 0 && y > 15 && x > 20 {
                    4
                } else {
                    0
                });
            }
        }
        ids[(22 * w) as usize] = 3;
        ids
    }

    #[test]
    fn strings_areas_and_boxes_are_pycocotools_own() {
        // Expected values printed by pycocotools 2.0.11: mask.encode(np.asfortranarray(ids == k)),
        // then mask.area and mask.toBbox of it.
        let ids = shapes();
        let found = IdMap::new(&ids, 37, 23).unwrap().instances();
        let got: Vec<(u16, String, u64, [u32; 4])> = found
            .iter()
            .map(|m| (m.id, compress(&m.counts), m.area, m.bbox))
            .collect();
        let want = [
            (1, "_21c06L2N2N2O000O20N10001N2N2N4J^=", 149, [3, 3, 15, 15]),
            (
                2,
                "\\>5b000000000000000000000000000000000",
                85,
                [20, 0, 17, 5],
            ),
            (3, "f01li0", 1, [0, 22, 1, 1]),
            (4, "c?7n1000000000", 42, [21, 16, 16, 7]),
        ];
        let want: Vec<(u16, String, u64, [u32; 4])> = want
            .iter()
            .map(|&(id, s, a, b)| (id, s.to_string(), a, b))
            .collect();
        assert_eq!(got, want);
        for m in &found {
            assert_eq!(m.counts.iter().map(|&c| u64::from(c)).sum::<u64>(), 37 * 23);
            let ones: u64 = m
                .counts
                .iter()
                .skip(1)
                .step_by(2)
                .map(|&c| u64::from(c))
                .sum();
            assert_eq!(ones, m.area, "object {}", m.id);
        }
    }

    #[test]
    fn runs_start_with_background_and_touch_the_edges() {
        // 4 × 3, rows top to bottom:  0 1 1 2 / 0 1 0 2 / 3 3 0 2
        let ids = [0, 1, 1, 2, 0, 1, 0, 2, 3, 3, 0, 2];
        let found = IdMap::new(&ids, 4, 3).unwrap().instances();
        let by_id = |id| found.iter().find(|m| m.id == id).unwrap();
        // Column-major: column 0 = [0, 0, 3], column 1 = [1, 1, 3], column 2 = [1, 0, 0], 3 = [2, 2, 2].
        assert_eq!(by_id(1).counts, vec![3, 2, 1, 1, 5]);
        assert_eq!(by_id(1).bbox, [1, 0, 2, 2]);
        // The right-hand column ends the image: no trailing background run.
        assert_eq!(by_id(2).counts, vec![9, 3]);
        assert_eq!(by_id(2).bbox, [3, 0, 1, 3]);
        // A run across a column boundary (bottom of column 0, then bottom of column 1).
        assert_eq!(by_id(3).counts, vec![2, 1, 2, 1, 6]);
        assert_eq!((by_id(3).area, by_id(3).bbox), (2, [0, 2, 2, 1]));
        // pycocotools 2.0.11's strings for these masks.
        let strings: Vec<String> = found.iter().map(|m| compress(&m.counts)).collect();
        assert_eq!(strings, ["321O4", "93", "21204"]);
    }

    #[test]
    fn an_object_owning_the_first_pixel_starts_with_an_empty_background_run() {
        let ids = [7, 7, 0, 7];
        let found = IdMap::new(&ids, 2, 2).unwrap().instances();
        assert_eq!(found.len(), 1, "background and absent ids give no mask");
        // Column 0 = [7, 0], column 1 = [7, 7].
        assert_eq!(found[0].counts, vec![0, 1, 1, 2]);
        assert_eq!(found[0].bbox, [0, 0, 2, 2]);
        assert_eq!(found[0].area, 3);
    }

    #[test]
    fn a_background_only_map_has_no_instance_and_a_wrong_size_is_refused() {
        assert!(IdMap::new(&[0; 6], 3, 2).unwrap().instances().is_empty());
        assert!(IdMap::new(&[0; 5], 3, 2).is_err());
    }

    #[test]
    fn large_and_shrinking_counts_use_several_characters() {
        // Each character carries 5 bits; a count that drops from the one two before is negative.
        // pycocotools 2.0.11: mask.frPyObjects({"size": [n, 1], "counts": c}, n, 1)["counts"].
        assert_eq!(compress(&[0]), "0");
        assert_eq!(compress(&[31, 32]), "o0P1");
        assert_eq!(compress(&[5, 1, 9, 2, 3]), "5191J");
        let long = [100_000, 3, 7, 2, 99_990, 1];
        assert_eq!(compress(&long), "PeQ337O_dQ3O");
        assert_eq!(decode(&compress(&long)), long);
    }

    /// `rleFrString`, the inverse of [`compress`] (test only).
    fn decode(s: &str) -> Vec<u32> {
        let bytes = s.as_bytes();
        let (mut counts, mut p) = (Vec::<i64>::new(), 0);
        while p < bytes.len() {
            let (mut x, mut k, mut more) = (0i64, 0, true);
            while more {
                let c = i64::from(bytes[p]) - 48;
                x |= (c & 0x1f) << (5 * k);
                more = c & 0x20 != 0;
                p += 1;
                k += 1;
                if !more && c & 0x10 != 0 {
                    x |= -1 << (5 * k);
                }
            }
            if counts.len() > 2 {
                x += counts[counts.len() - 2];
            }
            counts.push(x);
        }
        counts.into_iter().map(|c| c as u32).collect()
    }
}
