//! Rooms, boxes and planes of a scene file → meshes placed in the world.

use std::collections::HashSet;
use std::sync::Arc;

use glam::{Mat4, Quat, Vec3};

use super::MAX_LENGTH;
use super::resolve::{Resolver, check_name};
use crate::error::Result;
use crate::model::{Material, Mesh, Object, ObjectKind, parts};
use crate::primitives;
use crate::scene_file::{BoxSpec, PlaneSpec, RoomSpec, SurfaceSpec};

impl Resolver {
    pub(super) fn room(&mut self, room: &RoomSpec, out: &mut Vec<Object>) -> Result<()> {
        if let Some(floor) = &room.floor {
            self.surface(&format!("{}/floor", room.name), parts::FLOOR, floor, out)?;
        }
        let mut wall_names = HashSet::new();
        for (i, wall) in room.walls.iter().enumerate() {
            let name = match &wall.name {
                Some(n) => {
                    check_name(n).map_err(|m| {
                        self.invalid(format!("room {:?} wall name {n:?}: {m}", room.name))
                    })?;
                    if n == "floor" || n == "ceiling" {
                        return Err(self.invalid(format!(
                            "room {:?}: a wall cannot be called {n:?}",
                            room.name
                        )));
                    }
                    n.clone()
                }
                None => format!("wall{i}"),
            };
            if !wall_names.insert(name.clone()) {
                return Err(self.invalid(format!(
                    "room {:?}: duplicate wall name {name:?}",
                    room.name
                )));
            }
            self.surface(&format!("{}/{name}", room.name), parts::WALL, wall, out)?;
        }
        if let Some(ceiling) = &room.ceiling {
            self.surface(
                &format!("{}/ceiling", room.name),
                parts::CEILING,
                ceiling,
                out,
            )?;
        }
        Ok(())
    }

    pub(super) fn surface(
        &mut self,
        name: &str,
        part: &str,
        s: &SurfaceSpec,
        out: &mut Vec<Object>,
    ) -> Result<()> {
        let material = self.material(&s.material, Material::default(), name)?;
        let (mesh, transform) = match (&s.cuboid, &s.plane) {
            (Some(b), None) => self.box_mesh(b, name, material)?,
            (None, Some(p)) => self.plane_mesh(p, name, material)?,
            _ => return Err(self.invalid(format!("{name}: give exactly one of `box` or `plane`"))),
        };
        out.push(Object {
            name: name.to_string(),
            meshes: vec![Arc::new(mesh)],
            transform,
            kind: ObjectKind::Room,
            mesh_source: part.to_string(),
        });
        Ok(())
    }

    pub(super) fn box_mesh(
        &self,
        b: &BoxSpec,
        name: &str,
        material: Material,
    ) -> Result<(Mesh, Mat4)> {
        let lo = self.point(&b.min, &format!("{name}: box.min"))?;
        let hi = self.point(&b.max, &format!("{name}: box.max"))?;
        let size = hi - lo;
        if size.min_element().is_nan() || size.min_element() <= 0.0 {
            return Err(self.invalid(format!("{name}: box.max must exceed box.min on every axis")));
        }
        // A unit-free box of the right size, placed by a pure translation.
        Ok((
            primitives::cuboid(size.to_array(), material),
            Mat4::from_translation((lo + hi) / 2.0),
        ))
    }

    pub(super) fn plane_mesh(
        &self,
        p: &PlaneSpec,
        name: &str,
        material: Material,
    ) -> Result<(Mesh, Mat4)> {
        let centre = self.point(&p.center, &format!("{name}: plane.center"))?;
        for (k, v) in p.size.iter().enumerate() {
            self.positive(*v, &format!("{name}: plane.size[{k}]"), MAX_LENGTH)?;
        }
        let normal = self.direction(&p.normal, &format!("{name}: plane.normal"))?;
        // size[0] runs along the horizontal u = up × normal (x for floors and ceilings),
        // size[1] along v = normal × u (straight up for a vertical wall).
        let u = Vec3::Z.cross(normal);
        let u = if u.length() < 1e-6 {
            Vec3::X
        } else {
            u.normalize()
        };
        let v = normal.cross(u);
        let rotation = Quat::from_mat3(&glam::Mat3::from_cols(u, v, normal));
        let mesh = primitives::plane(p.size[0] as f32, p.size[1] as f32, material);
        Ok((mesh, Mat4::from_rotation_translation(rotation, centre)))
    }
}
