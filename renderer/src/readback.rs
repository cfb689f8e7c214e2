//! Copying a view's targets into the readback buffers and decoding them into a [`Frame`].

use std::sync::mpsc;

use crate::error::{Error, Result};
use crate::targets::{Targets, padded_row_bytes};
use crate::{Frame, Passes};

/// Bytes a pixel of the colour readback: RGBA8.
const COLOR_BYTES_PER_PIXEL: u32 = 4;
/// Bytes a pixel of the labels readback: depth bits and id, two u32 (the largest readback).
pub const LABELS_BYTES_PER_PIXEL: u32 = 8;
/// Bytes a pixel of the silhouette readback: one u16 id.
const SILHOUETTE_BYTES_PER_PIXEL: u32 = 2;

/// Copy the targets of the requested passes into their readback buffers.
pub fn copy_to_buffers(encoder: &mut wgpu::CommandEncoder, targets: &Targets, passes: Passes) {
    let (width, height) = (targets.width, targets.height);
    let extent = wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: 1,
    };
    let mut copy = |texture: &wgpu::Texture, buffer: &wgpu::Buffer, bpp: u32| {
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row_bytes(width, bpp)),
                    rows_per_image: Some(height),
                },
            },
            extent,
        );
    };
    if passes.color {
        copy(
            &targets.color,
            &targets.color_readback,
            COLOR_BYTES_PER_PIXEL,
        );
    }
    if passes.depth || passes.ids {
        copy(
            &targets.labels,
            &targets.labels_readback,
            LABELS_BYTES_PER_PIXEL,
        );
    }
    if passes.silhouette.is_some() {
        copy(
            &targets.silhouette,
            &targets.silhouette_readback,
            SILHOUETTE_BYTES_PER_PIXEL,
        );
    }
}

/// Wait for the submitted frame, map the requested readback buffers and decode them.
pub fn read_back(device: &wgpu::Device, targets: &Targets, passes: Passes) -> Result<Frame> {
    let Passes {
        color,
        depth,
        ids,
        silhouette,
    } = passes;
    let labels = depth || ids;
    map_and_wait(
        device,
        [
            (color, &targets.color_readback),
            (labels, &targets.labels_readback),
            (silhouette.is_some(), &targets.silhouette_readback),
        ],
    )?;
    let mut frame = Frame {
        width: targets.width,
        height: targets.height,
        rgb: Vec::new(),
        depth: Vec::new(),
        ids: Vec::new(),
        silhouette: Vec::new(),
    };
    if color {
        frame.rgb = read_color(targets)?;
    }
    if labels {
        (frame.depth, frame.ids) = read_labels(targets, depth, ids)?;
    }
    if silhouette.is_some() {
        frame.silhouette = read_silhouette(targets)?;
    }
    Ok(frame)
}

/// Map every wanted buffer for reading and block until all are mapped.
fn map_and_wait(device: &wgpu::Device, buffers: [(bool, &wgpu::Buffer); 3]) -> Result<()> {
    let (sender, receiver) = mpsc::channel();
    let mut pending = 0;
    for (wanted, buffer) in buffers {
        if wanted {
            let sender = sender.clone();
            buffer.map_async(wgpu::MapMode::Read, .., move |r| {
                let _ = sender.send(r);
            });
            pending += 1;
        }
    }
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Gpu(format!("waiting for the frame: {e}")))?;
    for _ in 0..pending {
        receiver
            .recv()
            .map_err(|_| Error::Gpu("readback callback never ran".into()))?
            .map_err(|e| Error::Gpu(format!("mapping a readback buffer: {e}")))?;
    }
    Ok(())
}

/// RGB8 from the mapped colour readback (alpha dropped, row padding skipped); unmaps it.
fn read_color(targets: &Targets) -> Result<Vec<u8>> {
    let (w, h) = (targets.width as usize, targets.height as usize);
    let pitch = padded_row_bytes(targets.width, COLOR_BYTES_PER_PIXEL) as usize;
    let mapped = targets
        .color_readback
        .get_mapped_range(..)
        .map_err(|e| Error::Gpu(format!("reading colour: {e}")))?;
    let mut rgb = Vec::with_capacity(w * h * 3);
    for row in mapped.chunks_exact(pitch) {
        for px in row[..w * 4].chunks_exact(4) {
            rgb.extend_from_slice(&px[..3]);
        }
    }
    drop(mapped);
    targets.color_readback.unmap();
    Ok(rgb)
}

/// Planar depth (`+inf` on background) and ids from the mapped labels readback, each only if
/// wanted (else empty); unmaps it.
fn read_labels(targets: &Targets, depth: bool, ids: bool) -> Result<(Vec<f32>, Vec<u16>)> {
    let (w, h) = (targets.width as usize, targets.height as usize);
    let pitch = padded_row_bytes(targets.width, LABELS_BYTES_PER_PIXEL) as usize;
    let mapped = targets
        .labels_readback
        .get_mapped_range(..)
        .map_err(|e| Error::Gpu(format!("reading depth and ids: {e}")))?;
    let mut depths = Vec::with_capacity(if depth { w * h } else { 0 });
    let mut id_values = Vec::with_capacity(if ids { w * h } else { 0 });
    for row in mapped.chunks_exact(pitch) {
        let words: &[u32] = bytemuck::cast_slice(&row[..w * 8]);
        for px in words.chunks_exact(2) {
            let id = px[1];
            if depth {
                depths.push(if id == 0 {
                    f32::INFINITY
                } else {
                    f32::from_bits(px[0])
                });
            }
            if ids {
                id_values.push(id as u16);
            }
        }
    }
    drop(mapped);
    targets.labels_readback.unmap();
    Ok((depths, id_values))
}

/// Silhouette ids from the mapped silhouette readback; unmaps it.
fn read_silhouette(targets: &Targets) -> Result<Vec<u16>> {
    let (w, h) = (targets.width as usize, targets.height as usize);
    let pitch = padded_row_bytes(targets.width, SILHOUETTE_BYTES_PER_PIXEL) as usize;
    let mapped = targets
        .silhouette_readback
        .get_mapped_range(..)
        .map_err(|e| Error::Gpu(format!("reading the silhouette: {e}")))?;
    let mut silhouette = Vec::with_capacity(w * h);
    for row in mapped.chunks_exact(pitch) {
        silhouette.extend(
            row[..w * 2]
                .chunks_exact(2)
                .map(|b| u16::from_ne_bytes([b[0], b[1]])),
        );
    }
    drop(mapped);
    targets.silhouette_readback.unmap();
    Ok(silhouette)
}
