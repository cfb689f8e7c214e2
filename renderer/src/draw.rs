//! Drawing a view's objects into an open render pass: the draw order, the shadow casters,
//! and the per-mesh pipeline and material choice of the label, silhouette and lit passes.

use glam::Mat4;

use crate::View;
use crate::gpu_scene::{GpuMesh, GpuScene};
use crate::materials::MaterialBindings;
use crate::pipelines::{LIT_VARIANTS, LitMaterial, lit_variant};
use crate::shadow;
/// Visible objects nearest-first (by bounding-box centre), so early depth rejection skips the
/// shading of hidden surfaces. Ties keep scene order: the result is deterministic per view.
pub fn draw_order(
    scene: &GpuScene,
    view: &View,
    transforms: &[Mat4],
    visible: &dyn Fn(usize) -> bool,
) -> Vec<usize> {
    let eye = view.camera.position_world();
    let mut keyed: Vec<(f64, usize)> = (0..scene.objects.len())
        .filter(|&i| visible(i))
        .map(|i| {
            let distance = scene.objects[i].local_bounds.map_or(0.0, |b| {
                let (lo, hi) = shadow::world_box(&transforms[i], b);
                (((lo + hi) / 2.0).as_dvec3() - eye).length()
            });
            (distance, i)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Draw the shadow casters: closed meshes under a transform that keeps their winding cast from
/// their light-facing side only (same depth map, half the fragments), all others from both.
pub fn draw_shadow_casters(
    pass: &mut wgpu::RenderPass<'_>,
    scene: &GpuScene,
    order: &[usize],
    transforms: &[Mat4],
    pipelines: &[wgpu::RenderPipeline; 2],
) {
    pass.set_vertex_buffer(0, scene.vertices.slice(..));
    pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
    let mut current: Option<usize> = None;
    for &i in order {
        pass.set_bind_group(
            1,
            &scene.object_bind_group,
            &[(i as u64 * scene.object_stride) as u32],
        );
        let keeps_winding = transforms[i].determinant() > 0.0;
        for &m in &scene.objects[i].meshes {
            let mesh = &scene.meshes[m];
            if mesh.index_count == 0 {
                continue;
            }
            let variant = usize::from(!(mesh.closed && keeps_winding));
            if current != Some(variant) {
                pass.set_pipeline(&pipelines[variant]);
                current = Some(variant);
            }
            pass.draw_indexed(
                mesh.first_index..mesh.first_index + mesh.index_count,
                mesh.base_vertex,
                0..1,
            );
        }
    }
}

/// How [`draw_objects`] picks each mesh's pipeline.
pub enum Pick<'a> {
    /// `[double_sided as usize]` (labels, silhouette).
    Sides(&'a [wgpu::RenderPipeline; 2]),
    /// `[lit_variant(..)]` for the lit colour pass; filled for every variant the pass draws
    /// (see [`lit_variants`]).
    Lit(&'a [Option<wgpu::RenderPipeline>; LIT_VARIANTS]),
}

/// The lit variant of every mesh `draw_objects` draws, in drawing order.
pub fn lit_variants<'s>(
    scene: &'s GpuScene,
    order: &'s [usize],
    materials: &'s MaterialBindings<'_>,
) -> impl Iterator<Item = usize> + 's {
    order.iter().flat_map(move |&i| {
        scene.objects[i]
            .meshes
            .iter()
            .enumerate()
            .filter(|(_, m)| scene.meshes[**m].index_count > 0)
            .map(move |(position, &m)| {
                let mesh = &scene.meshes[m];
                lit_variant(lit_material(materials.get(i, position), mesh))
            })
    })
}

/// How a mesh is shaded: the view's override decides the texture when there is one
/// (`binding`, from [`MaterialBindings::get`]) and is never emissive or unlit (it is a whole
/// PBR material); else the scene's material.
fn lit_material(binding: Option<(&wgpu::BindGroup, u32, bool)>, mesh: &GpuMesh) -> LitMaterial {
    match binding {
        Some((_, _, textured)) => LitMaterial {
            double_sided: mesh.double_sided,
            textured,
            emissive: false,
            unlit: false,
        },
        None => LitMaterial {
            double_sided: mesh.double_sided,
            textured: mesh.textured,
            emissive: mesh.emissive,
            unlit: mesh.unlit,
        },
    }
}

/// Draw the given objects in order (binding materials when `materials`: the scene's, or the
/// view's override of that object's mesh), each mesh with the pipeline `pick` names.
pub fn draw_objects(
    pass: &mut wgpu::RenderPass<'_>,
    scene: &GpuScene,
    order: &[usize],
    materials: Option<&MaterialBindings<'_>>,
    pick: Pick<'_>,
) {
    pass.set_vertex_buffer(0, scene.vertices.slice(..));
    pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
    let mut current: Option<usize> = None;
    for &i in order {
        let object = &scene.objects[i];
        pass.set_bind_group(
            1,
            &scene.object_bind_group,
            &[(i as u64 * scene.object_stride) as u32],
        );
        for (position, &m) in object.meshes.iter().enumerate() {
            let mesh = &scene.meshes[m];
            if mesh.index_count == 0 {
                continue;
            }
            let material = materials.map(|m| m.get(i, position));
            let (variant, pipeline) = match pick {
                Pick::Sides(pipelines) => {
                    let k = usize::from(mesh.double_sided);
                    (k, Some(&pipelines[k]))
                }
                Pick::Lit(pipelines) => {
                    let k = lit_variant(lit_material(material.flatten(), mesh));
                    (k, pipelines[k].as_ref())
                }
            };
            if current != Some(variant)
                && let Some(pipeline) = pipeline
            {
                pass.set_pipeline(pipeline);
                current = Some(variant);
            }
            match material {
                Some(Some((group, offset, _))) => pass.set_bind_group(2, group, &[offset]),
                Some(None) => pass.set_bind_group(2, &mesh.material, &[0]),
                None => {}
            }
            pass.draw_indexed(
                mesh.first_index..mesh.first_index + mesh.index_count,
                mesh.base_vertex,
                0..1,
            );
        }
    }
}
