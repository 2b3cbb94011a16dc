//! Several loads on one strand (the tool and the scalp, later its neighbours): [`Loads`] holds
//! any number behind `Box<dyn Load>`, a pair `(A, B)` is a load with typed access to both, and
//! an `Option<L>` is `L` or nothing (a strand of a scene with or without a scalp).
//!
//! Each part is applied, adds its residual and its Jacobian block in turn, so their forces add.
//! The solver's built-in point force ([`StrandDynamics::set_contact`]) is one slot: at most one
//! part may set it, and a part that does not use it must leave it alone in [`Load::apply`]
//! ([`super::ScalpContact`] does; [`super::TeethContact`] clears it, so it must come first).
//! Jumps: the next is the earliest of the parts'; passing it passes every part whose next jump
//! is due by then.

use crate::dynamics::{ContactUnsupported, Load, StrandDynamics};
use nalgebra::DMatrix;

/// Any number of loads on one strand, summed.
#[derive(Default)]
pub struct Loads(pub Vec<Box<dyn Load>>);

impl Load for Box<dyn Load> {
    fn apply(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
    ) -> Result<(), ContactUnsupported> {
        (**self).apply(t, y, dynamics)
    }
    fn add_residual(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        res: &mut [f64],
    ) {
        (**self).add_residual(t, y, dynamics, res)
    }
    fn next_jump(&self) -> Option<f64> {
        (**self).next_jump()
    }
    fn pass_jump(&mut self, t: f64) {
        (**self).pass_jump(t)
    }
    fn add_jacobian(
        &mut self,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        jac: &mut DMatrix<f64>,
    ) {
        (**self).add_jacobian(y, dynamics, jac)
    }
}

/// The parts' loads summed, in order (module documentation).
fn apply_all(
    parts: &mut [&mut dyn Load],
    t: f64,
    y: &[f64],
    dynamics: &mut dyn StrandDynamics,
) -> Result<(), ContactUnsupported> {
    parts.iter_mut().try_for_each(|p| p.apply(t, y, dynamics))
}

fn residual_all(
    parts: &mut [&mut dyn Load],
    t: f64,
    y: &[f64],
    dynamics: &mut dyn StrandDynamics,
    res: &mut [f64],
) {
    for p in parts {
        p.add_residual(t, y, dynamics, res);
    }
}

fn jacobian_all(
    parts: &mut [&mut dyn Load],
    y: &[f64],
    dynamics: &mut dyn StrandDynamics,
    jac: &mut DMatrix<f64>,
) {
    for p in parts {
        p.add_jacobian(y, dynamics, jac);
    }
}

/// The earliest jump of any part not yet passed.
fn next_of(parts: &[&dyn Load]) -> Option<f64> {
    parts
        .iter()
        .filter_map(|p| p.next_jump())
        .min_by(f64::total_cmp)
}

/// Passes the jump at `t` of every part whose next jump is due by `t` (once each: a part with
/// several jumps at one time is asked again by the integrator).
fn pass_all(parts: &mut [&mut dyn Load], t: f64) {
    for p in parts {
        if let Some(tj) = p.next_jump().filter(|&tj| tj <= t) {
            p.pass_jump(tj);
        }
    }
}

impl Load for Loads {
    fn apply(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
    ) -> Result<(), ContactUnsupported> {
        apply_all(&mut self.parts_mut(), t, y, dynamics)
    }
    fn add_residual(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        res: &mut [f64],
    ) {
        residual_all(&mut self.parts_mut(), t, y, dynamics, res)
    }
    fn next_jump(&self) -> Option<f64> {
        next_of(&self.0.iter().map(|p| &**p as &dyn Load).collect::<Vec<_>>())
    }
    fn pass_jump(&mut self, t: f64) {
        pass_all(&mut self.parts_mut(), t)
    }
    fn add_jacobian(
        &mut self,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        jac: &mut DMatrix<f64>,
    ) {
        jacobian_all(&mut self.parts_mut(), y, dynamics, jac)
    }
}

impl Loads {
    fn parts_mut(&mut self) -> Vec<&mut dyn Load> {
        self.0
            .iter_mut()
            .map(|p| &mut **p as &mut dyn Load)
            .collect()
    }
}

/// Two loads summed, `.0` first (module documentation).
impl<A: Load, B: Load> Load for (A, B) {
    fn apply(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
    ) -> Result<(), ContactUnsupported> {
        apply_all(&mut [&mut self.0, &mut self.1], t, y, dynamics)
    }
    fn add_residual(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        res: &mut [f64],
    ) {
        residual_all(&mut [&mut self.0, &mut self.1], t, y, dynamics, res)
    }
    fn next_jump(&self) -> Option<f64> {
        next_of(&[&self.0, &self.1])
    }
    fn pass_jump(&mut self, t: f64) {
        pass_all(&mut [&mut self.0, &mut self.1], t)
    }
    fn add_jacobian(
        &mut self,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        jac: &mut DMatrix<f64>,
    ) {
        jacobian_all(&mut [&mut self.0, &mut self.1], y, dynamics, jac)
    }
}

/// `Some(load)` is that load; `None` is no load ([`crate::dynamics::NoLoad`]).
impl<L: Load> Load for Option<L> {
    fn apply(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
    ) -> Result<(), ContactUnsupported> {
        self.as_mut().map_or(Ok(()), |l| l.apply(t, y, dynamics))
    }
    fn add_residual(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        res: &mut [f64],
    ) {
        if let Some(l) = self {
            l.add_residual(t, y, dynamics, res);
        }
    }
    fn next_jump(&self) -> Option<f64> {
        self.as_ref().and_then(|l| l.next_jump())
    }
    fn pass_jump(&mut self, t: f64) {
        if let Some(l) = self {
            l.pass_jump(t);
        }
    }
    fn add_jacobian(
        &mut self,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        jac: &mut DMatrix<f64>,
    ) {
        if let Some(l) = self {
            l.add_jacobian(y, dynamics, jac);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::NoLoad;

    /// A load with scripted jumps that records which it passed.
    struct Jumps {
        due: Vec<f64>,
        passed: Vec<f64>,
    }

    impl Load for Jumps {
        fn apply(
            &mut self,
            _t: f64,
            _y: &[f64],
            _d: &mut dyn StrandDynamics,
        ) -> Result<(), ContactUnsupported> {
            Ok(())
        }
        fn next_jump(&self) -> Option<f64> {
            self.due.first().copied()
        }
        fn pass_jump(&mut self, t: f64) {
            assert_eq!(
                Some(t),
                self.next_jump(),
                "passed a jump that was not the next"
            );
            self.passed.push(self.due.remove(0));
        }
    }

    // Reference: the merged order of the parts' jump lists, written out by hand.
    #[test]
    fn jumps_of_the_parts_come_in_time_order_and_each_is_passed_once() {
        let mut both = (
            Jumps {
                due: vec![0.1, 0.3],
                passed: vec![],
            },
            Jumps {
                due: vec![0.2, 0.3],
                passed: vec![],
            },
        );
        let mut seen = vec![];
        while let Some(t) = both.next_jump() {
            seen.push(t);
            both.pass_jump(t);
        }
        // 0.3 is due in both: one stop passes both.
        assert_eq!(seen, [0.1, 0.2, 0.3]);
        assert_eq!(both.0.passed, [0.1, 0.3]);
        assert_eq!(both.1.passed, [0.2, 0.3]);
        let mut many = Loads(vec![
            Box::new(NoLoad),
            Box::new(Jumps {
                due: vec![0.5],
                passed: vec![],
            }),
            Box::new(Jumps {
                due: vec![0.25],
                passed: vec![],
            }),
        ]);
        assert_eq!(many.next_jump(), Some(0.25));
        many.pass_jump(0.25);
        assert_eq!(many.next_jump(), Some(0.5));
        many.pass_jump(0.5);
        assert_eq!(many.next_jump(), None);
    }
}
