//! A planar arm's replay in rapier2d. The arm is rebuilt as a fixed base body and one dynamic
//! body per link, chained by revolute multibody joints; each body's frame has its origin on the
//! link's joint and x along the link. Joint torques are applied as equal and opposite torques on
//! the two links a joint connects (rapier reports no motor torques for multibodies).

use nalgebra::Vector2;
use rapier2d_f64 as rapier;
use rapier2d_f64::prelude::{
    MassProperties, RevoluteJointBuilder, RigidBodyBuilder, RigidBodyHandle, Vector,
};

use super::drift::HAND_DRIFT_LIMIT;
use super::engine::{Observed, ReplayCase, engine_inverse_dynamics, judge};
use super::report::{ReplayKind, ReplayLimits, ReplayReport};
use super::settings::ReplaySettings;
use crate::error::{Error, Result};
use crate::motion::{Plan, Sample};
use crate::planar::arm::Arm;
use crate::planar::path::Path;

// One source for both engines, compiled here over rapier2d.
#[allow(
    clippy::duplicate_mod,
    reason = "multibody.rs is compiled once per rapier crate"
)]
#[path = "multibody.rs"]
mod multibody;
use multibody::MultibodyWorld;

/// Largest torque disagreement accepted, as a fraction of the joint's limit (1 %).
pub const TORQUE_AGREEMENT: f64 = 0.01;
/// Largest open-loop joint drift accepted (rad): 1 mrad.
pub const JOINT_DRIFT_LIMIT: f64 = 1e-3;

/// A revolute joint's angle is the third of rapier2d's joint coordinates (x, y, angle).
const ANGLE_COORDINATE: usize = 2;

/// The joint torques rapier's multibody of `arm` needs for every sample's planned (q, qd, qdd):
/// the torques the plan asks of an arm whose parameters are `arm`'s (e.g. a corner of a
/// model-error box).
pub fn engine_torques(samples: &[Sample], arm: &Arm, settings: &ReplaySettings) -> Result<Vec<Vec<f64>>> {
    settings.validate()?;
    arm.validate("arm")?;
    crate::motion::plan_file::check_samples(samples, arm.dof())?;
    let mut engine = EngineArm::new(arm)?;
    samples
        .iter()
        .map(|s| engine.inverse_dynamics(&s.q, &s.qd, &s.qdd, settings.probe_step))
        .collect()
}

/// Replays a planar `plan` in rapier2d with another arm model (same number of links), e.g. to
/// show that a wrong model is caught.
pub fn replay_with_arm(plan: &Plan, arm: &Arm, settings: &ReplaySettings) -> Result<ReplayReport> {
    settings.validate()?;
    arm.validate("arm")?;
    let samples = &plan.samples;
    let n = arm.dof();
    if samples.len() < 2 {
        return Err(Error::invalid(
            "samples",
            samples.len(),
            "a replay needs at least 2 samples",
        ));
    }
    if plan.scenario.arm.planar().map_or(0, Arm::dof) != n {
        return Err(Error::invalid(
            "arm.links",
            n,
            format!(
                "the replayed arm must have as many links as the plan's ({})",
                plan.scenario.arm.planar().map_or(0, Arm::dof)
            ),
        ));
    }
    crate::motion::plan_file::check_samples(samples, n)?;
    settings.check_work(samples[samples.len() - 1].t - samples[0].t, samples.len())?;
    let path = plan.scenario.build_path()?;
    // A transfer from or to a given configuration has no path to keep.
    let transfers: Vec<[f64; 2]> = plan
        .run
        .iter()
        .flat_map(|r| [r.transfer_in, r.transfer_out])
        .flatten()
        .collect();
    let off_path = |t: f64| transfers.iter().any(|[a, b]| *a <= t && t <= *b);

    let mut engine = EngineArm::new(arm)?;
    let joints = arm.joint_limits();
    let case = ReplayCase {
        kind: ReplayKind::Planar,
        joint_names: Vec::new(),
        joints: &joints,
        limits: ReplayLimits {
            torque_agreement: TORQUE_AGREEMENT,
            torque_tolerance: Some(plan.scenario.planner.certificate.tolerance),
            hand_drift: HAND_DRIFT_LIMIT,
            joint_drift: Some(JOINT_DRIFT_LIMIT),
            first_order_extrapolation: true,
        },
    };
    // The planned hand is in the samples.
    judge(
        &mut engine,
        samples,
        case,
        settings,
        |_| Ok(()),
        |engine, _, k| {
            let q = engine.joint_angles()?;
            let hand = engine.hand()?;
            let planned = &samples[k];
            let hand_error = ((hand[0] - planned.x).powi(2) + (hand[1] - planned.y).powi(2)).sqrt();
            Ok(Observed {
                q,
                hand: hand.to_vec(),
                hand_error,
                path_error: Some(if off_path(planned.t) {
                    0.0
                } else {
                    distance_to_path(&path, planned.s, hand)
                }),
                rotation_error: None,
            })
        },
    )
}

/// Distance from `point` to the path, by Newton's method on the foot of the perpendicular,
/// started from the planned arc length `s`; a run-in or run-out (s beyond [0, L]) lies on the
/// path's tangent line there, and the foot stays on that side.
fn distance_to_path(path: &Path, s: f64, point: [f64; 2]) -> f64 {
    use crate::motion::certificate::planar_point;
    let p = Vector2::new(point[0], point[1]);
    let (lowest, highest) = (s.min(0.0), s.max(path.length()));
    let mut s = s;
    for _ in 0..8 {
        let f = planar_point(path, s);
        let r = f.position - p;
        let slope = 1.0 + r.dot(&f.curvature);
        if slope <= 0.0 {
            break;
        }
        let next = (s - r.dot(&f.tangent) / slope).clamp(lowest, highest);
        let done = (next - s).abs() < 1e-15;
        s = next;
        if done {
            break;
        }
    }
    let d = (planar_point(path, s).position - p).norm();
    if d.is_finite() { d } else { f64::INFINITY }
}

/// The arm as a rapier2d multibody.
pub(crate) struct EngineArm {
    world: MultibodyWorld,
    /// Base first, then the links.
    bodies: Vec<RigidBodyHandle>,
    lengths: Vec<f64>,
}

impl EngineArm {
    pub(crate) fn new(arm: &Arm) -> Result<EngineArm> {
        let mut physics = rapier::prelude::PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, -arm.gravity);
        let mut bodies = vec![physics.insert_body(RigidBodyBuilder::fixed())];
        let mut handle = None;
        let mut anchor = 0.0;
        for link in &arm.links {
            let body = physics.insert_body(
                RigidBodyBuilder::dynamic()
                    .additional_mass_properties(MassProperties::new(
                        Vector::new(link.com, 0.0),
                        link.mass,
                        link.inertia,
                    ))
                    .can_sleep(false),
            );
            let joint = RevoluteJointBuilder::new()
                .local_anchor1(Vector::new(anchor, 0.0))
                .local_anchor2(Vector::new(0.0, 0.0))
                .contacts_enabled(false);
            let parent = bodies[bodies.len() - 1];
            handle = physics.insert_multibody_joint(parent, body, joint);
            if handle.is_none() {
                return Err(Error::Unsupported {
                    what: "rapier refused a joint of the arm's chain".to_string(),
                });
            }
            bodies.push(body);
            anchor = link.length;
        }
        let handle = handle.ok_or_else(|| Error::invalid("arm.links", 0, "the arm has no link"))?;
        let world = MultibodyWorld::new(
            physics,
            handle,
            &bodies[1..],
            &format!("a {}-link arm", arm.dof()),
        )?;
        Ok(EngineArm {
            world,
            bodies,
            lengths: arm.links.iter().map(|l| l.length).collect(),
        })
    }

    /// Puts the multibody in the state (q, qd) and updates the link bodies.
    pub(crate) fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        self.world.set_state(q, qd)
    }

    /// Joint torques as equal and opposite torques on the two bodies each joint connects.
    pub(crate) fn set_torques(&mut self, tau: &[f64]) {
        for (k, &body) in self.bodies.iter().enumerate() {
            // Body k is driven by joint k (1-based) and reacts to joint k + 1.
            let own = if k >= 1 { tau[k - 1] } else { 0.0 };
            let reaction = tau.get(k).copied().unwrap_or(0.0);
            if let Some(rb) = self.world.physics.bodies.get_mut(body) {
                rb.reset_torques(false);
                rb.add_torque(own - reaction, false);
            }
        }
    }

    pub(crate) fn step(&mut self, dt: f64, substeps: usize) {
        self.world.step(dt, substeps);
    }

    pub(crate) fn joint_angles(&mut self) -> Result<Vec<f64>> {
        self.world.joint_angles()
    }

    /// The joint rates.
    pub(crate) fn joint_rates(&mut self) -> Result<Vec<f64>> {
        Ok(self
            .world
            .multibody()?
            .generalized_velocity()
            .iter()
            .copied()
            .collect())
    }

    /// The hand: the tip of the last link, from rapier's own link pose.
    pub(crate) fn hand(&mut self) -> Result<[f64; 2]> {
        let tip = self.lengths[self.lengths.len() - 1];
        let multibody = self.world.multibody()?;
        let last = multibody.num_links() - 1;
        let link = multibody.link(last).ok_or_else(|| Error::Unsupported {
            what: "rapier lost the arm's last link".to_string(),
        })?;
        let p = link.local_to_world().transform_point(Vector::new(tip, 0.0));
        Ok([p.x, p.y])
    }

    /// The joint torques rapier needs for accelerations `qdd` at (q, qd).
    pub(crate) fn inverse_dynamics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        dt: f64,
    ) -> Result<Vec<f64>> {
        engine_inverse_dynamics(self, q, qd, qdd, dt)
    }
}
#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::planar::dynamics::{gravity_torques, inverse_dynamics};
    use crate::planar::kinematics::Elbow;
    use crate::planner::plan;
    use crate::progress::NoProgress;
    use crate::scenario::PlannerKind;
    use crate::scenario::{ElbowChoice, Scenario};
    use std::sync::OnceLock;

    fn replay(plan: &Plan, settings: &ReplaySettings) -> Result<ReplayReport> {
        replay_with_arm(plan, plan.scenario.planar_arm("a rapier2d replay")?, settings)
    }

    /// Coarser than the default so the tests stay fast in debug builds; the drift this leaves is
    /// rapier's first-order integration error, still well inside the 0.1 mm budget.
    fn test_settings() -> ReplaySettings {
        ReplaySettings {
            step: 1e-5,
            substeps: 1,
            ..ReplaySettings::default()
        }
    }

    /// The fixed-orientation baseline on a coarser orientation grid (fast in debug builds).
    fn fixed_plan() -> Plan {
        let mut scenario = Scenario::paper();
        scenario.planner.baseline.eta_count = 36;
        plan(&scenario, PlannerKind::Fixed, &NoProgress).unwrap()
    }

    /// One fixed-orientation plan in the horizontal plane, shared by the tests.
    fn horizontal_plan() -> &'static Plan {
        static PLAN: OnceLock<Plan> = OnceLock::new();
        PLAN.get_or_init(fixed_plan)
    }

    /// The paper planner on a coarse search grid: its plans have the same structure (pieces of
    /// constant Ra, torques on the limits) as the default's, and it runs in a few seconds.
    fn paper_plan() -> Plan {
        let mut scenario = Scenario::paper();
        scenario.planner.elbow = ElbowChoice::Positive;
        let paper = &mut scenario.planner.paper;
        paper.speed_start = 0.9;
        paper.speed_step = 0.2;
        paper.speed_resolution = 0.1;
        paper.eta_count = 12;
        paper.rv_count = 7;
        paper.densify_levels = 1;
        plan(&scenario, PlannerKind::Paper, &NoProgress).unwrap()
    }

    fn summary(report: &ReplayReport) -> String {
        format!(
            "torque difference {:?}, engine ratio {:?}, joint drift {:?}, hand drift {:.3e} m, path drift {:?} m",
            report.torque_difference,
            report.engine_torque_ratio,
            report.joint_drift,
            report.hand_drift,
            report.path_drift
        )
    }

    /// What an engine that agrees with our dynamics must show.
    fn assert_agrees(plan: &Plan, report: &ReplayReport) {
        assert!(report.ok(), "{:?}; {}", report.failures(), summary(report));
        // The probes are exact up to the probe step's O(dt) Coriolis term: far below 1 %.
        for d in &report.torque_difference {
            assert!(*d < 1e-6, "{}", summary(report));
        }
        // The engine's torques are within limits where the certificate says the plan's are.
        for (r, c) in report
            .engine_torque_ratio
            .iter()
            .zip(&plan.certificate.max_torque_ratio)
        {
            assert!((r - c).abs() < 1e-3, "{}", summary(report));
        }
        assert_eq!(report.series.len(), plan.samples.len());
    }

    #[test]
    fn engine_holds_the_arm_at_rest_with_our_gravity_torques() {
        let mut arm = Arm::paper();
        arm.gravity = 9.81;
        let mut engine = EngineArm::new(&arm).unwrap();
        for q in [[0.3, -0.7, 1.1], [-1.2, 2.0, -0.4], [0.0, 0.0, 0.0]] {
            let tau = engine.inverse_dynamics(&q, &[0.0; 3], &[0.0; 3], 1e-9).unwrap();
            let ours = gravity_torques(&arm, &q);
            for i in 0..3 {
                assert!(
                    (tau[i] - ours[i]).abs() < 1e-9 * (1.0 + ours[i].abs()),
                    "q = {q:?}, joint {}: rapier {} vs ours {}",
                    i + 1,
                    tau[i],
                    ours[i]
                );
            }
        }
    }

    #[test]
    fn engine_agrees_with_a_fixed_orientation_plan() {
        let plan = horizontal_plan();
        let report = replay(plan, &test_settings()).unwrap();
        assert_agrees(plan, &report);
    }

    #[test]
    fn engine_agrees_with_a_motion_in_a_vertical_plane() {
        // The horizontal plan's motion with the torques it needs under gravity (planning in a
        // vertical plane bisects on the speed, too slow for a debug test).
        let mut plan = horizontal_plan().clone();
        plan.scenario.arm.planar_mut().expect("a planar arm").gravity = 9.81;
        for s in &mut plan.samples {
            inverse_dynamics(
                plan.scenario.arm.planar().expect("a planar arm"),
                &s.q,
                &s.qd,
                &s.qdd,
                &mut s.tau,
            );
        }
        let report = replay(&plan, &test_settings()).unwrap();
        for d in &report.torque_difference {
            assert!(*d < 1e-6, "{}", summary(&report));
        }
        assert!(report.hand_drift < HAND_DRIFT_LIMIT, "{}", summary(&report));
    }

    #[test]
    fn engine_agrees_with_a_paper_planner_plan() {
        let plan = paper_plan();
        assert_eq!(plan.elbow, Elbow::Positive);
        let report = replay(&plan, &test_settings()).unwrap();
        assert_agrees(&plan, &report);
    }

    #[test]
    fn replay_rejects_torques_five_percent_too_high() {
        let mut plan = horizontal_plan().clone();
        for s in &mut plan.samples {
            for t in &mut s.tau {
                *t *= 1.05;
            }
        }
        let report = replay(&plan, &test_settings()).unwrap();
        eprintln!("torques x 1.05: {}", summary(&report));
        assert!(!report.ok());
        // The worst joint runs at its limit, so its disagreement is about 5 % of the limit.
        let worst = report.torque_difference.iter().fold(0.0, |a: f64, b| a.max(*b));
        assert!(worst > 0.04, "{}", summary(&report));
        assert!(report.hand_drift > HAND_DRIFT_LIMIT, "{}", summary(&report));
    }

    #[test]
    fn replay_rejects_a_wrong_link_mass() {
        let plan = horizontal_plan();
        let mut arm = plan.scenario.arm.planar().expect("a planar arm").clone();
        arm.links[2].mass *= 1.05;
        let report = replay_with_arm(plan, &arm, &test_settings()).unwrap();
        eprintln!("link 3 mass x 1.05: {}", summary(&report));
        assert!(!report.ok());
        assert!(
            report.torque_difference[2] > TORQUE_AGREEMENT,
            "{}",
            summary(&report)
        );
    }

    #[test]
    fn replay_refuses_malformed_plans() {
        let plan = horizontal_plan();
        let mut short = plan.clone();
        short.samples.truncate(1);
        assert!(matches!(
            replay(&short, &test_settings()),
            Err(Error::InvalidParameter { field, .. }) if field == "samples"
        ));
        let mut ragged = plan.clone();
        ragged.samples[3].qd.pop();
        assert!(matches!(
            replay(&ragged, &test_settings()),
            Err(Error::InvalidParameter { field, .. }) if field == "samples[3].qd"
        ));
        let mut two_links = plan.scenario.arm.planar().expect("a planar arm").clone();
        two_links.links.pop();
        assert!(matches!(
            replay_with_arm(plan, &two_links, &test_settings()),
            Err(Error::InvalidParameter { field, .. }) if field == "arm.links"
        ));
        let bad = ReplaySettings {
            substeps: 0,
            ..ReplaySettings::default()
        };
        assert!(replay(plan, &bad).is_err());
    }
}
