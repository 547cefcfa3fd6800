//! The rapier world both replays build their arm in, written once and compiled twice: `planar`
//! includes this file over rapier2d and `spatial` over rapier3d-f64, each naming its crate
//! `rapier`, the coordinate of a revolute joint's angle `ANGLE_COORDINATE`, and its `EngineArm`
//! (which holds this world as `world` and applies joint torques with `set_torques`). rapier
//! itself is one source compiled for two dimensions in the same way.

use nalgebra::DVector;

use super::rapier::prelude::{Multibody, MultibodyJointHandle, PhysicsWorld, RigidBodyHandle};
use super::{ANGLE_COORDINATE, EngineArm};
use crate::error::{Error, Result};
use crate::replay::engine::{Engine, lost_multibody};

/// One chain joint of the multibody.
#[derive(Debug, Clone, Copy)]
struct ChainJoint {
    /// Its link in the multibody.
    link: usize,
    /// Index of its degree of freedom in rapier's generalized coordinates.
    dof: usize,
}

/// A rapier world holding the arm as one reduced-coordinates multibody, without damping or
/// joint friction; its chain joints in chain order (base to tool).
pub(crate) struct MultibodyWorld {
    pub(crate) physics: PhysicsWorld,
    /// Any joint of the multibody (each names it).
    handle: MultibodyJointHandle,
    joints: Vec<ChainJoint>,
}

impl MultibodyWorld {
    /// Completes the multibody of `handle` in `physics`, whose chain joints move the bodies
    /// `chain` (base to tool); `arm` names the arm in errors ("a 3-link arm").
    pub(crate) fn new(
        mut physics: PhysicsWorld,
        handle: MultibodyJointHandle,
        chain: &[RigidBodyHandle],
        arm: &str,
    ) -> Result<MultibodyWorld> {
        let multibody = physics
            .multibody_joints
            .get_mut(handle)
            .map(|(mb, _)| mb)
            .ok_or_else(lost_multibody)?;
        // The root becomes a fixed (0-DOF) joint once rapier sees that its body is fixed.
        multibody.forward_kinematics(&physics.bodies, true);
        if multibody.ndofs() != chain.len() {
            return Err(Error::Unsupported {
                what: format!(
                    "rapier built a multibody with {} degrees of freedom for {arm}",
                    multibody.ndofs()
                ),
            });
        }
        // rapier damps every angular multibody DOF by 0.1 N m s/rad by default; the arm has no
        // damping, and no joint friction.
        multibody.damping_mut().fill(0.0);
        multibody.frictions_mut().fill(0.0);
        let joints = chain
            .iter()
            .map(|body| {
                let link = physics
                    .multibody_joints
                    .rigid_body_link(*body)
                    .map(|l| l.id)
                    .ok_or_else(lost_multibody)?;
                let dof = physics
                    .multibody_joints
                    .get(handle)
                    .and_then(|(mb, _)| mb.link(link))
                    .map(|l| l.assembly_id())
                    .ok_or_else(lost_multibody)?;
                Ok(ChainJoint { link, dof })
            })
            .collect::<Result<_>>()?;
        Ok(MultibodyWorld {
            physics,
            handle,
            joints,
        })
    }

    pub(crate) fn multibody(&mut self) -> Result<&mut Multibody> {
        self.physics
            .multibody_joints
            .get_mut(self.handle)
            .map(|(mb, _)| mb)
            .ok_or_else(lost_multibody)
    }

    /// The chain's joint angles (rad), base to tool.
    pub(crate) fn joint_angles(&mut self) -> Result<Vec<f64>> {
        let joints = self.joints.clone();
        let multibody = self.multibody()?;
        joints
            .iter()
            .map(|j| {
                multibody
                    .link(j.link)
                    .map(|l| l.joint().coords()[ANGLE_COORDINATE])
                    .ok_or_else(lost_multibody)
            })
            .collect()
    }

    /// Puts the multibody in the state (q, qd), chain order, and updates the bodies.
    pub(crate) fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        let current = self.joint_angles()?;
        let n = self.joints.len();
        let mut displacement = vec![0.0; n];
        let mut velocity = vec![0.0; n];
        for (k, joint) in self.joints.iter().enumerate() {
            displacement[joint.dof] = q[k] - current[k];
            velocity[joint.dof] = qd[k];
        }
        let physics = &mut self.physics;
        let multibody = physics
            .multibody_joints
            .get_mut(self.handle)
            .map(|(mb, _)| mb)
            .ok_or_else(lost_multibody)?;
        multibody.apply_displacements(&displacement);
        multibody.generalized_velocity_mut().copy_from_slice(&velocity);
        multibody.forward_kinematics(&physics.bodies, false);
        multibody.update_rigid_bodies(&mut physics.bodies, true);
        Ok(())
    }

    /// One pipeline step of `dt` with `substeps` solver iterations.
    pub(crate) fn step(&mut self, dt: f64, substeps: usize) {
        self.physics.integration_parameters.dt = dt;
        self.physics.integration_parameters.num_solver_iterations = substeps;
        self.physics.step();
    }

    /// The chain joints' accelerations rapier computed at the start of the last step.
    fn accelerations(&mut self) -> Result<DVector<f64>> {
        let dofs: Vec<usize> = self.joints.iter().map(|j| j.dof).collect();
        let a = self.multibody()?.generalized_acceleration().into_owned();
        Ok(DVector::from_iterator(dofs.len(), dofs.iter().map(|&d| a[d])))
    }
}

impl Engine for EngineArm {
    fn put_state(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        self.world.set_state(q, qd)
    }
    fn put_torques(&mut self, tau: &[f64]) {
        self.set_torques(tau);
    }
    fn advance(&mut self, dt: f64, substeps: usize) {
        self.world.step(dt, substeps);
    }
    fn chain_accelerations(&mut self) -> Result<DVector<f64>> {
        self.world.accelerations()
    }
}
