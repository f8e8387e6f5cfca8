//! Physical units: the dimension algebra and how the checker infers it.
//!
//! A literal without a unit, and a network output, is *free*: it takes whatever unit its
//! context needs. Everything else has a known dimension, and `+`, `-`, comparisons and
//! assignments must agree.

use crate::syntax::{UnitAtom, UnitExpr};
use std::fmt;
use std::ops::{Div, Mul};

/// Exponents of metre, second, kilogram and radian.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Unit {
    pub m: i32,
    pub s: i32,
    pub kg: i32,
    pub rad: i32,
}

/// The unit of an expression: known, or free to take the context's unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    Free,
    Known(Unit),
}

impl Unit {
    pub const NONE: Unit = Unit { m: 0, s: 0, kg: 0, rad: 0 };
    pub const SECOND: Unit = Unit { m: 0, s: 1, kg: 0, rad: 0 };

    pub fn from_expr(u: &UnitExpr) -> Unit {
        let mut out = Unit::NONE;
        for (atom, pow) in &u.factors {
            match atom {
                UnitAtom::Metre => out.m += pow,
                UnitAtom::Second => out.s += pow,
                UnitAtom::Kilogram => out.kg += pow,
                UnitAtom::Radian => out.rad += pow,
                UnitAtom::One => {}
            }
        }
        out
    }

    pub fn pow(self, k: i32) -> Unit {
        Unit {
            m: self.m.saturating_mul(k),
            s: self.s.saturating_mul(k),
            kg: self.kg.saturating_mul(k),
            rad: self.rad.saturating_mul(k),
        }
    }

    /// The square root, when every exponent is even.
    pub fn sqrt(self) -> Option<Unit> {
        let even = |e: i32| e % 2 == 0;
        (even(self.m) && even(self.s) && even(self.kg) && even(self.rad)).then_some(Unit {
            m: self.m / 2,
            s: self.s / 2,
            kg: self.kg / 2,
            rad: self.rad / 2,
        })
    }

    /// Dimensionless, counting radians as dimensionless (angles feed `sin` and `cos`).
    pub fn is_angle_or_none(self) -> bool {
        self.m == 0 && self.s == 0 && self.kg == 0
    }
}

impl Mul for Unit {
    type Output = Unit;
    fn mul(self, o: Unit) -> Unit {
        Unit { m: self.m + o.m, s: self.s + o.s, kg: self.kg + o.kg, rad: self.rad + o.rad }
    }
}

impl Div for Unit {
    type Output = Unit;
    fn div(self, o: Unit) -> Unit {
        self * o.pow(-1)
    }
}

/// Product: free when either side is free (a gain takes the unit it needs).
impl Mul for Dim {
    type Output = Dim;
    fn mul(self, o: Dim) -> Dim {
        match (self, o) {
            (Dim::Known(a), Dim::Known(b)) => Dim::Known(a * b),
            _ => Dim::Free,
        }
    }
}

impl Div for Dim {
    type Output = Dim;
    fn div(self, o: Dim) -> Dim {
        match (self, o) {
            (Dim::Known(a), Dim::Known(b)) => Dim::Known(a / b),
            _ => Dim::Free,
        }
    }
}

impl fmt::Display for Unit {
    /// `m/s^2`, `kg*m/s^2`, `1/s`, `1` for dimensionless.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts = [("kg", self.kg), ("m", self.m), ("rad", self.rad), ("s", self.s)];
        let show = |name: &str, e: i32| {
            if e == 1 { name.to_string() } else { format!("{name}^{e}") }
        };
        let num: Vec<String> = parts.iter().filter(|p| p.1 > 0).map(|p| show(p.0, p.1)).collect();
        let den: Vec<String> = parts.iter().filter(|p| p.1 < 0).map(|p| show(p.0, -p.1)).collect();
        let num = if num.is_empty() { "1".to_string() } else { num.join("*") };
        if den.is_empty() { write!(f, "{num}") } else { write!(f, "{num}/{}", den.join("/")) }
    }
}

impl Dim {
    pub fn unit(u: Unit) -> Dim {
        Dim::Known(u)
    }

    /// The common unit of two sides that must agree, or both units when they do not.
    pub fn join(self, o: Dim) -> Result<Dim, (Unit, Unit)> {
        match (self, o) {
            (Dim::Known(a), Dim::Known(b)) if a != b => Err((a, b)),
            (Dim::Known(a), _) | (_, Dim::Known(a)) => Ok(Dim::Known(a)),
            _ => Ok(Dim::Free),
        }
    }

    /// Whether a value of this unit can stand where `want` is needed.
    pub fn fits(self, want: Dim) -> bool {
        self.join(want).is_ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn algebra_and_display() {
        let m = Unit { m: 1, ..Unit::NONE };
        let accel = m / Unit::SECOND.pow(2);
        assert_eq!(accel.to_string(), "m/s^2");
        assert_eq!((Unit::NONE / Unit::SECOND).to_string(), "1/s");
        assert_eq!(accel * Unit::SECOND, m / Unit::SECOND);
        assert_eq!(m.pow(2).sqrt(), Some(m));
        assert_eq!(m.sqrt(), None);
    }

    #[test]
    fn free_takes_the_context_unit() {
        let m = Dim::Known(Unit { m: 1, ..Unit::NONE });
        assert_eq!(Dim::Free.join(m), Ok(m));
        assert!(m.join(Dim::Known(Unit::SECOND)).is_err());
        assert_eq!(Dim::Free * m, Dim::Free);
    }
}
