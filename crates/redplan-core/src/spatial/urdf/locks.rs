//! Where the joints off the chain sit: locked where the scenario says, a `<mimic>` joint where its
//! rule puts it, each within its limits.

use std::collections::{BTreeMap, HashMap};

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use super::{ChainSpec, Loader, MAX_LENGTH, joint_type_name};
use crate::error::{Error, Result, compact_exact};

/// How far a lock on a mimic joint may be from the position its `<mimic>` gives it (rad or m),
/// and how far a mimic position may lie outside the joint's limits: rounding, not a choice.
const MIMIC_AGREEMENT: f64 = 1e-12;

impl<'a> Loader<'a> {
    /// The locked position of an off-chain joint as a transform of its child in its frame.
    pub(super) fn locked_motion(&self, joint: &urdf_rs::Joint) -> Result<Isometry3<f64>> {
        let element = format!("joint '{}'", joint.name);
        let value = self.locked.get(&joint.name).copied();
        let position = value.unwrap_or(0.0);
        match joint.joint_type {
            urdf_rs::JointType::Fixed => Ok(Isometry3::identity()),
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                let axis = self.axis(&element, joint)?;
                Ok(Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&axis, position),
                ))
            }
            urdf_rs::JointType::Prismatic => {
                let axis = self.axis(&element, joint)?;
                Ok(Isometry3::from_parts(
                    Translation3::from(axis.into_inner() * position),
                    UnitQuaternion::identity(),
                ))
            }
            ref other => match value {
                None => Ok(Isometry3::identity()),
                Some(v) => Err(self.err(
                    &element,
                    format!(
                        "a {} joint cannot be locked at one position (locked.{} = {v}); leave it out \
                         to lock it at its origin",
                        joint_type_name(other),
                        joint.name
                    ),
                )),
            },
        }
    }

    /// The positions of the joints off the chain: each locked joint where `spec` locks it, and
    /// each joint with a `<mimic>` at `multiplier * q + offset` of the joint it mimics (followed
    /// through mimics of mimics; `q` is 0 for a joint not locked). Refuses a locked joint the URDF
    /// does not have, one on the chain, a non-finite position, a lock on a mimic joint that
    /// disagrees with its rule, and a position (locked or by mimic) outside the joint's limits
    /// ([`Loader::mimic_positions`] refuses bad `<mimic>` tags).
    pub(super) fn check_locked(
        &self,
        robot: &'a urdf_rs::Robot,
        spec: &ChainSpec,
        chain: &[&urdf_rs::Joint],
    ) -> Result<BTreeMap<String, f64>> {
        for (name, value) in &spec.locked {
            let field = format!("chain.locked.{name}");
            if !self.joints.contains_key(name.as_str()) {
                return Err(Error::invalid(
                    field,
                    value,
                    format!("{} has no joint of that name", self.source),
                ));
            }
            if chain.iter().any(|j| &j.name == name) {
                return Err(Error::invalid(
                    field,
                    value,
                    "is a joint of the chain; only joints off the chain are locked",
                ));
            }
            if !value.is_finite() {
                return Err(Error::invalid(field, value, "must be a finite number"));
            }
            let joint = self.joints[name.as_str()];
            let limited = matches!(
                joint.joint_type,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic
            );
            let (lower, upper) = (joint.limit.lower, joint.limit.upper);
            if limited && lower <= upper && !(lower <= *value && *value <= upper) {
                return Err(Error::invalid(
                    field,
                    value,
                    format!(
                        "is outside the joint's limits [{lower}, {upper}] in {}",
                        self.source
                    ),
                ));
            }
        }
        let mut positions = spec.locked.clone();
        for (joint, position, root) in self.mimic_positions(robot, spec, chain)? {
            let Some(mimic) = &joint.mimic else { continue };
            let follows = format!(
                "follows the joint '{}' by <mimic> (multiplier {}, offset {})",
                mimic.joint,
                compact_exact(mimic.multiplier.unwrap_or(1.0)),
                compact_exact(mimic.offset.unwrap_or(0.0))
            );
            let root_at = spec.locked.get(&root.name).copied().unwrap_or(0.0);
            let at = format!(
                "{} with '{}' at {}",
                compact_exact(position),
                root.name,
                compact_exact(root_at)
            );
            if let Some(&given) = spec.locked.get(&joint.name)
                && (given - position).abs() > MIMIC_AGREEMENT
            {
                return Err(Error::invalid(
                    format!("chain.locked.{}", joint.name),
                    compact_exact(given),
                    format!(
                        "disagrees with the URDF: the joint {follows}, which puts it at {at}; \
                         leave it out (it follows '{}')",
                        root.name
                    ),
                ));
            }
            let limits = &joint.limit;
            let bounded = matches!(
                joint.joint_type,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic
            );
            if bounded
                && (position < limits.lower - MIMIC_AGREEMENT || position > limits.upper + MIMIC_AGREEMENT)
            {
                let outside = format!(
                    "is outside the joint's limits [{}, {}]",
                    compact_exact(limits.lower),
                    compact_exact(limits.upper)
                );
                return Err(match spec.locked.get(&root.name) {
                    Some(&q) => Error::invalid(
                        format!("chain.locked.{}", root.name),
                        compact_exact(q),
                        format!(
                            "puts the joint '{}' at {}, which {outside} (the joint {follows})",
                            joint.name,
                            compact_exact(position)
                        ),
                    ),
                    None => self.err(
                        format!("joint '{}'", joint.name),
                        format!("{follows}, which puts it at {at}, which {outside}"),
                    ),
                });
            }
            positions.insert(joint.name.clone(), position);
        }
        Ok(positions)
    }

    /// Every joint off the chain with a `<mimic>`, in the file's order, with the position its
    /// rule gives it and the joint at the top of its mimics (the one that moves on its own).
    /// Chains of mimics are followed by a loop with the positions found kept, so a long chain is
    /// neither recursion nor quadratic. Refuses a mimic of a joint the URDF does not have, of a
    /// joint of the chain (its position would move with the arm), on a joint with no single
    /// position, with non-finite numbers, and mimics that form a cycle.
    fn mimic_positions(
        &self,
        robot: &'a urdf_rs::Robot,
        spec: &ChainSpec,
        chain: &[&urdf_rs::Joint],
    ) -> Result<Vec<(&'a urdf_rs::Joint, f64, &'a urdf_rs::Joint)>> {
        let on_chain = |name: &str| chain.iter().any(|j| j.name == name);
        let mut found: HashMap<&str, (f64, &urdf_rs::Joint)> = HashMap::new();
        let mut out = Vec::new();
        for start in robot
            .joints
            .iter()
            .filter(|j| j.mimic.is_some() && !on_chain(&j.name))
        {
            // Up the mimics from `start` to a joint already resolved or one without <mimic>.
            let mut path: Vec<&urdf_rs::Joint> = Vec::new();
            let mut on_path: HashMap<&str, usize> = HashMap::new();
            let mut at: &urdf_rs::Joint = start;
            let top = loop {
                if let Some(&known) = found.get(at.name.as_str()) {
                    break known;
                }
                let Some(mimic) = &at.mimic else {
                    break (spec.locked.get(&at.name).copied().unwrap_or(0.0), at);
                };
                let element = format!("joint '{}'", at.name);
                if let Some(&k) = on_path.get(at.name.as_str()) {
                    let names: Vec<String> = path[k..].iter().map(|j| format!("'{}'", j.name)).collect();
                    return Err(self.err(
                        format!("joint '{}'", path[k].name),
                        format!(
                            "the <mimic> tags of the joints {} form a cycle; a mimic must lead to a \
                             joint that moves on its own",
                            names.join(", ")
                        ),
                    ));
                }
                self.bounded(
                    &element,
                    "<mimic multiplier offset>",
                    &[mimic.multiplier.unwrap_or(1.0), mimic.offset.unwrap_or(0.0)],
                    MAX_LENGTH,
                    "",
                )?;
                if !matches!(
                    at.joint_type,
                    urdf_rs::JointType::Revolute
                        | urdf_rs::JointType::Continuous
                        | urdf_rs::JointType::Prismatic
                        | urdf_rs::JointType::Fixed
                ) {
                    return Err(self.err(
                        &element,
                        format!(
                            "is a {} joint with a <mimic>; only a joint with one position can follow another",
                            joint_type_name(&at.joint_type)
                        ),
                    ));
                }
                let target = self.joints.get(mimic.joint.as_str()).copied().ok_or_else(|| {
                    self.err(
                        &element,
                        format!(
                            "<mimic joint=\"{}\"> names a joint the URDF does not have",
                            mimic.joint
                        ),
                    )
                })?;
                if on_chain(&target.name) {
                    return Err(self.err(
                        &element,
                        format!(
                            "mimics the joint '{}' of the chain; a joint off the chain is locked, it \
                             cannot follow a joint that moves with the arm",
                            target.name
                        ),
                    ));
                }
                on_path.insert(at.name.as_str(), path.len());
                path.push(at);
                at = target;
            };
            let (mut position, root) = top;
            for joint in path.into_iter().rev() {
                if let Some(mimic) = &joint.mimic {
                    position = mimic.multiplier.unwrap_or(1.0) * position + mimic.offset.unwrap_or(0.0);
                }
                found.insert(joint.name.as_str(), (position, root));
            }
            let (position, root) = found[start.name.as_str()];
            out.push((start, position, root));
        }
        Ok(out)
    }
}
