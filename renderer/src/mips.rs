//! CPU mip chains for sRGB textures (box filter in linear light), so minified textures do not
//! alias. Built once at upload.

fn srgb_to_linear(c: u8) -> f32 {
    let c = f32::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb(l: f32) -> u8 {
    let l = l.clamp(0.0, 1.0);
    let c = if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0 + 0.5) as u8
}

/// Level 0 (the input) followed by every smaller level down to 1×1, tightly packed RGBA8.
/// Colour channels are averaged in linear light, alpha linearly.
pub fn mip_chain(rgba8: &[u8], width: u32, height: u32) -> Vec<Vec<u8>> {
    let lut: Vec<f32> = (0..=255u8).map(srgb_to_linear).collect();
    let mut levels = vec![rgba8.to_vec()];
    let (mut w, mut h) = (width as usize, height as usize);
    while w > 1 || h > 1 {
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let src = &levels[levels.len() - 1];
        let mut dst = vec![0u8; nw * nh * 4];
        for y in 0..nh {
            for x in 0..nw {
                // Source block: 2×2, or 1 wide/high when that side is already 1.
                let xs = [(2 * x).min(w - 1), (2 * x + 1).min(w - 1)];
                let ys = [(2 * y).min(h - 1), (2 * y + 1).min(h - 1)];
                let mut acc = [0.0f32; 4];
                for &sy in &ys {
                    for &sx in &xs {
                        let p = &src[(sy * w + sx) * 4..][..4];
                        for c in 0..3 {
                            acc[c] += lut[usize::from(p[c])];
                        }
                        acc[3] += f32::from(p[3]) / 255.0;
                    }
                }
                let out = &mut dst[(y * nw + x) * 4..][..4];
                for c in 0..3 {
                    out[c] = linear_to_srgb(acc[c] / 4.0);
                }
                out[3] = ((acc[3] / 4.0).clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
            }
        }
        levels.push(dst);
        (w, h) = (nw, nh);
    }
    levels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_halves_down_to_one_pixel_and_averages_in_linear_light() {
        // 4×2: black and white columns alternate.
        let px = |v: u8| [v, v, v, 255];
        let row: Vec<u8> = [0, 255, 0, 255].iter().flat_map(|&v| px(v)).collect();
        let image = [row.clone(), row].concat();
        let chain = mip_chain(&image, 4, 2);
        assert_eq!(
            chain.iter().map(Vec::len).collect::<Vec<_>>(),
            vec![32, 8, 4]
        );
        // Half black, half white in linear light is 0.5 → sRGB 188, not 128.
        assert_eq!(&chain[2][..], &[188, 188, 188, 255]);
    }
}
