//! What the renderer draws besides the table and the features: oriented
//! boxes (the obstacles of the collision geometry) and bright distractor
//! discs on their top faces, all fixed in the base frame.
//!
//! The table-top obstacle and anything else lying entirely at or below the
//! table plane is not a solid here: the opaque, infinite, textured table
//! plane already shows (or hides) it, and drawing its top face as a flat
//! box face would replace the texture the tracker's background model
//! relies on.

use common::config::{CollisionConfig, RenderConfig};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// A box whose highest point is at most this far above the table plane is
/// part of the table, m.
const ON_TABLE_TOLERANCE_M: f64 = 1e-3;
/// A face is a "top face" (it carries distractors) when its outward normal
/// is within 60 deg of the base +z.
const MIN_TOP_NORMAL_Z: f64 = 0.5;
/// Distractors float this far above their face so that depth rounding never
/// puts them behind it, m.
const DISTRACTOR_LIFT_M: f64 = 2e-4;
/// Distractor centres on one face are at least this many radii apart (they
/// must stay separate blobs), and tries per distractor before giving up.
const MIN_SEPARATION_RADII: f64 = 3.0;
const PLACEMENT_TRIES: usize = 200;

/// An oriented, opaque box.
#[derive(Debug, Clone, PartialEq)]
pub struct SolidBox {
    /// Name, for messages (the obstacle's, or "object_body").
    pub name: String,
    /// Centre frame of the box (its axes are the box's edges), in the frame
    /// the box is fixed in: the base frame for obstacles, the object frame
    /// for the object's body.
    pub pose: Isometry3<f64>,
    /// Half edge lengths along the box's x, y, z, m.
    pub half_extents_m: Vector3<f64>,
    /// Grey of a face whose outward normal is the base +z (Lambert shading
    /// for the others).
    pub grey: f64,
}

/// A flat one-sided disc fixed in the base frame (a distractor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpotDisc {
    /// Disc frame in the base frame: origin at the centre, +z the side it
    /// is seen from.
    pub b_t_disc: Isometry3<f64>,
    pub radius_m: f64,
    pub grey: f64,
}

/// The static part of the scene: obstacles and distractors (base frame).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scene {
    /// Drawn as solids (empty unless `draw_obstacles`).
    pub obstacles: Vec<SolidBox>,
    pub distractors: Vec<SpotDisc>,
}

impl Scene {
    /// The obstacles of `collision` that stand above the table plane of
    /// `render` (as solids when `render.draw_obstacles`), and
    /// `render.distractors_per_obstacle` distractors on the top face of each,
    /// placed by `render.distractor_seed`. An obstacle pose that does not
    /// parse is an error naming the obstacle.
    pub fn from_collision(
        collision: &CollisionConfig,
        render: &RenderConfig,
    ) -> Result<Scene, String> {
        let mut rng = StdRng::seed_from_u64(render.distractor_seed);
        let mut scene = Scene::default();
        for obstacle in &collision.obstacles {
            let pose = obstacle
                .pose
                .to_isometry()
                .map_err(|e| format!("obstacle `{}`: {e}", obstacle.name))?;
            let solid = SolidBox {
                name: obstacle.name.clone(),
                pose,
                half_extents_m: Vector3::from(obstacle.size_m) * 0.5,
                grey: render.obstacle_grey,
            };
            if solid.highest_z_m() <= render.table_height_m + ON_TABLE_TOLERANCE_M {
                continue;
            }
            if let Some(face) = solid.top_face() {
                scene.distractors.extend(face.scatter(
                    render.distractors_per_obstacle as usize,
                    render.distractor_radius_m,
                    render.distractor_grey,
                    &mut rng,
                ));
            }
            if render.draw_obstacles {
                scene.obstacles.push(solid);
            }
        }
        Ok(scene)
    }
}

/// A rectangular face: its frame (origin at the face centre, z the outward
/// normal) and half sizes along its x and y.
struct Face {
    frame: Isometry3<f64>,
    half_m: [f64; 2],
}

impl SolidBox {
    /// The eight corners in the frame the box is fixed in.
    pub fn corners(&self) -> [Point3<f64>; 8] {
        let h = self.half_extents_m;
        std::array::from_fn(|k| {
            let s = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
            self.pose * Point3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z)
        })
    }

    fn highest_z_m(&self) -> f64 {
        self.corners().iter().map(|p| p.z).fold(f64::MIN, f64::max)
    }

    /// The face whose outward normal points most nearly up, if it is within
    /// 60 deg of up.
    fn top_face(&self) -> Option<Face> {
        let axes = self.pose.rotation.to_rotation_matrix();
        let (axis, sign) = (0..3)
            .flat_map(|a| [(a, 1.0), (a, -1.0)])
            .max_by(|x, y| (x.1 * axes[(2, x.0)]).total_cmp(&(y.1 * axes[(2, y.0)])))?;
        let normal = sign * axes.matrix().column(axis).into_owned();
        if normal.z < MIN_TOP_NORMAL_Z {
            return None;
        }
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let centre = self.pose.translation.vector + normal * self.half_extents_m[axis];
        let x = axes.matrix().column(u).into_owned();
        let y = normal.cross(&x);
        let rotation = UnitQuaternion::from_basis_unchecked(&[x, y, normal]);
        Some(Face {
            frame: Isometry3::from_parts(Translation3::from(centre), rotation),
            half_m: [self.half_extents_m[u], self.half_extents_m[v]],
        })
    }
}

impl Face {
    /// Up to `count` discs of `radius_m` wholly inside the face, uniformly
    /// placed and kept apart; fewer when the face is too small for them.
    fn scatter(&self, count: usize, radius_m: f64, grey: f64, rng: &mut StdRng) -> Vec<SpotDisc> {
        let [hx, hy] = [self.half_m[0] - radius_m, self.half_m[1] - radius_m];
        let mut placed: Vec<[f64; 2]> = Vec::with_capacity(count);
        if hx <= 0.0 || hy <= 0.0 {
            return Vec::new();
        }
        let apart = MIN_SEPARATION_RADII * radius_m;
        for _ in 0..count {
            let spot = (0..PLACEMENT_TRIES)
                .map(|_| [rng.random_range(-hx..=hx), rng.random_range(-hy..=hy)])
                .find(|p| {
                    placed
                        .iter()
                        .all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= apart)
                });
            placed.extend(spot);
        }
        placed
            .iter()
            .map(|p| SpotDisc {
                b_t_disc: self.frame * Translation3::new(p[0], p[1], DISTRACTOR_LIFT_M),
                radius_m,
                grey,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cluttered() -> RenderConfig {
        RenderConfig {
            draw_obstacles: true,
            distractors_per_obstacle: 4,
            ..RenderConfig::default()
        }
    }

    #[test]
    fn obstacles_above_the_table_become_solids_and_the_table_top_does_not() {
        let collision = CollisionConfig::default();
        let scene = Scene::from_collision(&collision, &cluttered()).expect("scene");
        let names: Vec<&str> = scene.obstacles.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["textbook_1", "textbook_2", "binder", "pliers"]);
        let binder = &scene.obstacles[2];
        assert!((binder.half_extents_m - Vector3::new(0.145, 0.135, 0.02)).amax() < 1e-12);
        assert_eq!(binder.grey, 120.0);
        // Off by default: no solids, no distractors.
        let plain = Scene::from_collision(&collision, &RenderConfig::default()).expect("scene");
        assert_eq!(plain, Scene::default());
    }

    #[test]
    fn distractors_lie_on_top_faces_inside_their_rims_and_apart() {
        let collision = CollisionConfig::default();
        let config = cluttered();
        let scene = Scene::from_collision(&collision, &config).expect("scene");
        assert_eq!(scene.distractors.len(), 16);
        for (k, spot) in scene.distractors.iter().enumerate() {
            let owner = &scene.obstacles[k / 4];
            // In the box frame: on the top face (z = +h), the disc inside it.
            let local = owner.pose.inverse() * spot.b_t_disc;
            let c = local.translation.vector;
            let h = owner.half_extents_m;
            assert!((c.z - h.z - DISTRACTOR_LIFT_M).abs() < 1e-9, "{k}: {c}");
            assert!(c.x.abs() <= h.x - spot.radius_m + 1e-12, "{k}: {c}");
            assert!(c.y.abs() <= h.y - spot.radius_m + 1e-12, "{k}: {c}");
            let normal = spot.b_t_disc.rotation * Vector3::z();
            assert!((normal - Vector3::z()).amax() < 1e-9, "{k}: faces up");
            assert_eq!(spot.grey, config.distractor_grey);
            for other in &scene.distractors[k + 1..] {
                let d =
                    (other.b_t_disc.translation.vector - spot.b_t_disc.translation.vector).norm();
                assert!(d >= MIN_SEPARATION_RADII * spot.radius_m - 1e-12);
            }
        }
        // Seeded: the same seed, the same spots; another seed, others.
        let again = Scene::from_collision(&collision, &config).expect("scene");
        assert_eq!(again, scene);
        let reseeded = RenderConfig {
            distractor_seed: 12,
            ..config
        };
        let other = Scene::from_collision(&collision, &reseeded).expect("scene");
        assert_ne!(other.distractors, scene.distractors);
    }

    #[test]
    fn a_tilted_box_carries_distractors_on_its_most_upward_face() {
        let mut collision = CollisionConfig::default();
        collision.obstacles.truncate(1);
        // Turned 70 deg about x: its +y face (normal z = sin 70) is the top.
        collision.obstacles[0].pose.rot_deg = "Rz(30) Rx(70)".into();
        let scene = Scene::from_collision(&collision, &cluttered()).expect("scene");
        assert_eq!(scene.distractors.len(), 4);
        let owner = &scene.obstacles[0];
        let h = owner.half_extents_m;
        for spot in &scene.distractors {
            let local = owner.pose.inverse() * spot.b_t_disc;
            let c = local.translation.vector;
            assert!((c.y - h.y - DISTRACTOR_LIFT_M).abs() < 1e-9, "{c}");
            assert!(c.x.abs() <= h.x && c.z.abs() <= h.z, "{c}");
            let normal = local.rotation * Vector3::z();
            assert!((normal - Vector3::y()).amax() < 1e-9, "{normal}");
        }
    }
}
