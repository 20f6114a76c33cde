//! Tire parameters: the flexible-ring group and the rigid-ring group (SPEC §2).
//!
//! All values are SI. The two groups are separate identifications (the ring's own
//! n = 1 translation stiffness is not the rim–belt spring stiffness); neither is
//! derived from the other.

use crate::error::{Error, Result, non_negative, positive};

/// Largest length field (R, b, R_c; h and h0 are below R) a tire may have (m).
pub const MAX_LENGTH: f64 = 2.0;
/// Highest inflation pressure p0 a tire may have (Pa).
pub const MAX_PRESSURE: f64 = 1e8;

/// One entry of the field table [`Tire::FIELDS`]: the public (Python) name, the
/// description, the SI unit and whether SPEC §8 allows zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldSpec {
    /// Public name (SPEC §2), as in Python and TOML.
    pub name: &'static str,
    /// One-line description.
    pub doc: &'static str,
    /// SI unit ("-" for a ratio).
    pub unit: &'static str,
    /// Zero allowed (else finite and > 0).
    pub may_be_zero: bool,
}

/// The one definition of the tire's fields: the struct, [`Tire::FIELDS`],
/// [`Tire::fields`] and [`Tire::set`] are all generated from this list.
macro_rules! tire_fields {
    ($( #[doc = $doc:literal] $field:ident : $name:literal, $unit:literal, $zero:literal; )*) => {
        /// Parameters of one tire. Field names follow SPEC §2 in snake case
        /// (`r` is R, `ei` is EI, `i_b` is I_b, `r_c` is R_c).
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Tire {
            $( #[doc = $doc] pub $field: f64, )*
        }

        impl Tire {
            /// The field table, in declaration order (exported to Python as
            /// `_tirering.TIRE_FIELDS`).
            pub const FIELDS: &'static [FieldSpec] = &[
                $( FieldSpec { name: $name, doc: $doc.trim_ascii(), unit: $unit, may_be_zero: $zero }, )*
            ];

            /// Number of fields.
            pub const N_FIELDS: usize = [$($name),*].len();

            /// Every field with its public (Python) name, in declaration order.
            pub fn fields(&self) -> [(&'static str, f64); Self::N_FIELDS] {
                [ $( ($name, self.$field), )* ]
            }

            fn slot(&mut self, name: &str) -> Option<&mut f64> {
                match name {
                    $( $name => Some(&mut self.$field), )*
                    _ => None,
                }
            }
        }
    };
}

tire_fields! {
    /// Ring width b (m).
    b: "b", "m", false;
    /// Ring thickness h (m).
    h: "h", "m", false;
    /// Effective density of the ring (kg/m^3).
    rho: "rho", "kg/m^3", false;
    /// Mean radius of the ring reference line R (m).
    r: "R", "m", false;
    /// Inflation pressure p0 (Pa).
    p0: "p0", "Pa", true;
    /// In-plane bending stiffness EI (N m^2).
    ei: "EI", "N m^2", true;
    /// Radial sidewall foundation stiffness per unit circumferential length (N/m^2).
    k_u: "k_u", "N/m^2", true;
    /// Tangential sidewall foundation stiffness per unit circumferential length (N/m^2).
    k_v: "k_v", "N/m^2", true;
    /// Radial foundation damping (N s/m^2).
    c_u: "c_u", "N s/m^2", true;
    /// Tangential foundation damping (N s/m^2).
    c_v: "c_v", "N s/m^2", true;
    /// Tread thickness from the ring reference line (m); free outer radius R + h0.
    h0: "h0", "m", false;
    /// Tread normal stiffness per unit circumferential length k'_E (N/m^2).
    k_tread_n: "k_tread_n", "N/m^2", false;
    /// Tread tangential stiffness per unit circumferential length k'_G (N/m^2).
    k_tread_t: "k_tread_t", "N/m^2", false;
    /// Rigid ring (belt) mass (kg).
    m_b: "m_b", "kg", false;
    /// Rim–belt horizontal spring (N/m).
    k_bx: "k_bx", "N/m", false;
    /// Rim–belt vertical spring (N/m).
    k_bz: "k_bz", "N/m", false;
    /// Rim–belt torsional spring (N m/rad).
    k_bt: "k_bt", "N m/rad", false;
    /// Belt polar moment of inertia (kg m^2).
    i_b: "I_b", "kg m^2", false;
    /// Damping ratio of the horizontal rim–belt mode.
    zeta_bx: "zeta_bx", "-", true;
    /// Damping ratio of the vertical rim–belt mode.
    zeta_bz: "zeta_bz", "-", true;
    /// Damping ratio of the rim–belt torsion mode.
    zeta_bt: "zeta_bt", "-", true;
    /// Rim radius where a counterbalance sits (m).
    r_c: "R_c", "m", false;
    /// Softening of the normal tread law with compression c, F = k'_E c / (1 + s c/h0) (-; 0: linear).
    tread_softening: "tread_softening", "-", true;
    /// Lateral tread (brush) stiffness per unit circumferential length k'_Y (N/m^2); SPEC §13 [C] 1.0e7: a cornering stiffness of about 15 F_z/rad at 4 kN, belt free.
    k_tread_y: "k_tread_y", "N/m^2", true;
    /// Rim–belt lateral spring (N/m); SPEC §13 [C] m_b (2 pi 41.5 Hz)^2, MF-Swift FREQ_LAT of a 205/60R15 on the paper's belt.
    k_by: "k_by", "N/m", false;
    /// Rim–belt tilt spring about X (N m/rad); SPEC §13 [C] = k_bpsi.
    k_bgamma: "k_bgamma", "N m/rad", false;
    /// Rim–belt yaw spring about Z (N m/rad); SPEC §13 [C] I_bz (2 pi 53.5 Hz)^2, MF-Swift FREQ_YAW.
    k_bpsi: "k_bpsi", "N m/rad", false;
    /// Belt moment of inertia about X, tilt (kg m^2); SPEC §13 [C] I_b/2 (thin ring).
    i_bx: "I_bx", "kg m^2", false;
    /// Belt moment of inertia about Z, yaw (kg m^2); SPEC §13 [C] I_b/2 (thin ring).
    i_bz: "I_bz", "kg m^2", false;
    /// Damping ratio of the lateral rim–belt mode; SPEC §13 [C] 0.04.
    zeta_by: "zeta_by", "-", true;
    /// Damping ratio of the tilt rim–belt mode; SPEC §13 [C] 0.04.
    zeta_bgamma: "zeta_bgamma", "-", true;
    /// Damping ratio of the yaw rim–belt mode; SPEC §13 [C] 0.04.
    zeta_bpsi: "zeta_bpsi", "-", true;
    /// Half the rim width, the flange planes where two-plane balancing puts its masses (m); SPEC §13 [C] 0.0825 m, the paper's 16x6.5J rim.
    rim_half_width: "rim_half_width", "m", false;
}

/// MF-Swift lateral belt frequency of the 205/60R15 set behind the §13 defaults (Hz).
pub const FREQ_LAT: f64 = 41.5;
/// MF-Swift yaw belt frequency of that set (Hz).
pub const FREQ_YAW: f64 = 53.5;

impl Tire {
    /// The paper's 205/55R16 tire (SPEC §2), with k'_E = k_Es/h0 and k'_G = k_Gs/h0.
    pub fn paper_205_55r16() -> Self {
        let h0 = 0.0125;
        let m_b = 6.9;
        let r = 0.32;
        let i_b = m_b * r * r;
        let i_bz = i_b / 2.0;
        let k_bpsi = i_bz * (2.0 * std::f64::consts::PI * FREQ_YAW).powi(2);
        Tire {
            b: 0.172,
            h: 0.018,
            rho: 1600.0,
            r,
            p0: 2.4e5,
            ei: 2.0,
            k_u: 6.3e5,
            k_v: 1.89e5,
            c_u: 200.0,
            c_v: 60.0,
            h0,
            k_tread_n: 3.3e5 / h0,
            k_tread_t: 3.93e5 / h0,
            tread_softening: 0.0,
            m_b,
            k_bx: 1.7e6,
            k_bz: 1.04e6,
            k_bt: 2.72e3,
            i_b,
            zeta_bx: 0.04,
            zeta_bz: 0.04,
            zeta_bt: 0.04,
            r_c: 0.2032,
            k_tread_y: 1.0e7,
            k_by: m_b * (2.0 * std::f64::consts::PI * FREQ_LAT).powi(2),
            k_bgamma: k_bpsi,
            k_bpsi,
            i_bx: i_b / 2.0,
            i_bz,
            zeta_by: 0.04,
            zeta_bgamma: 0.04,
            zeta_bpsi: 0.04,
            rim_half_width: 0.0825,
        }
    }

    /// Cross-section area A = b h (m^2).
    pub fn area(&self) -> f64 {
        self.b * self.h
    }

    /// Mass per unit circumferential length rho A (kg/m).
    pub fn rho_a(&self) -> f64 {
        self.rho * self.b * self.h
    }

    /// Free (unloaded) outer radius R + h0 (m).
    pub fn free_radius(&self) -> f64 {
        self.r + self.h0
    }

    /// Set a field by its public (Python) name; an unknown name is an error.
    pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
        let Some(slot) = self.slot(name) else {
            return Err(Error::invalid(name, value, "the name of a Tire field"));
        };
        *slot = value;
        Ok(())
    }

    /// Value of a field by its public name.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.fields().iter().find(|f| f.0 == name).map(|f| f.1)
    }

    /// Validate every field (SPEC §8): all finite; c_u, c_v, zeta_*, EI, p0, k_u, k_v
    /// may be zero; all others strictly positive; h0 < R and h < R; k_u + k_v > 0
    /// (otherwise the ring has no support at all).
    pub fn validate(&self) -> Result<()> {
        for (spec, (name, value)) in Self::FIELDS.iter().zip(self.fields()) {
            if spec.may_be_zero {
                non_negative(name, value)?;
            } else {
                positive(name, value)?;
            }
        }
        // SPEC §8: a magnitude that only makes sense in another unit is refused with a
        // hint, not guessed: no tire length reaches 2 m (a value in mm typed as m) and
        // no inflation pressure exceeds 100 MPa.
        for (spec, (name, value)) in Self::FIELDS.iter().zip(self.fields()) {
            if spec.unit == "m" && value >= MAX_LENGTH {
                return Err(Error::invalid(
                    name,
                    value,
                    format!("< {MAX_LENGTH} m ({value} looks like mm: give metres, {value}e-3)"),
                ));
            }
        }
        if self.p0 > MAX_PRESSURE {
            return Err(Error::invalid(
                "p0",
                self.p0,
                format!("0 <= p0 <= {MAX_PRESSURE:e} Pa (2.4 bar is 2.4e5 Pa)"),
            ));
        }
        if self.h0 >= self.r {
            return Err(Error::invalid(
                "h0",
                self.h0,
                format!("0 < h0 < R = {}", self.r),
            ));
        }
        if self.h >= self.r {
            return Err(Error::invalid(
                "h",
                self.h,
                format!("0 < h < R = {}", self.r),
            ));
        }
        if self.k_u + self.k_v <= 0.0 {
            return Err(Error::invalid(
                "k_u",
                self.k_u,
                "k_u + k_v > 0 (the ring needs a foundation)",
            ));
        }
        Ok(())
    }

    /// Viscous damping of the horizontal rim–belt spring, 2 zeta sqrt(k m) (N s/m).
    pub fn c_bx(&self) -> f64 {
        2.0 * self.zeta_bx * (self.k_bx * self.m_b).sqrt()
    }

    /// Viscous damping of the vertical rim–belt spring (N s/m).
    pub fn c_bz(&self) -> f64 {
        2.0 * self.zeta_bz * (self.k_bz * self.m_b).sqrt()
    }

    /// Viscous damping of the torsional rim–belt spring (N m s/rad).
    pub fn c_bt(&self) -> f64 {
        2.0 * self.zeta_bt * (self.k_bt * self.i_b).sqrt()
    }

    /// Viscous damping of the lateral rim–belt spring, 2 zeta sqrt(k m) (N s/m).
    pub fn c_by(&self) -> f64 {
        2.0 * self.zeta_by * (self.k_by * self.m_b).sqrt()
    }

    /// Viscous damping of the tilt rim–belt spring (N m s/rad).
    pub fn c_bgamma(&self) -> f64 {
        2.0 * self.zeta_bgamma * (self.k_bgamma * self.i_bx).sqrt()
    }

    /// Viscous damping of the yaw rim–belt spring (N m s/rad).
    pub fn c_bpsi(&self) -> f64 {
        2.0 * self.zeta_bpsi * (self.k_bpsi * self.i_bz).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_tire_is_valid_and_matches_spec_table() {
        let t = Tire::paper_205_55r16();
        t.validate().unwrap();
        assert!((t.k_tread_n - 2.64e7).abs() < 1e-6 * 2.64e7);
        assert!((t.k_tread_t - 3.144e7).abs() < 1e-6 * 3.144e7);
        assert!((t.i_b - 0.70656).abs() < 1e-12);
        // SPEC §13's rounded figures of the lateral defaults
        assert!((t.k_by / 4.69e5 - 1.0).abs() < 1e-3, "{}", t.k_by);
        assert!((t.k_bpsi / 3.99e4 - 1.0).abs() < 1e-3, "{}", t.k_bpsi);
        assert_eq!(t.k_bgamma, t.k_bpsi);
        assert_eq!(t.i_bx + t.i_bz, t.i_b);
        // the undamped belt frequencies are the MF-Swift ones
        let f = |k: f64, m: f64| (k / m).sqrt() / (2.0 * std::f64::consts::PI);
        assert!((f(t.k_by, t.m_b) - FREQ_LAT).abs() < 1e-9);
        assert!((f(t.k_bpsi, t.i_bz) - FREQ_YAW).abs() < 1e-9);
    }

    #[test]
    fn every_strictly_positive_field_rejects_zero_and_every_field_rejects_nan() {
        let base = Tire::paper_205_55r16();
        let names: Vec<&str> = base.fields().iter().map(|f| f.0).collect();
        for (i, name) in names.iter().enumerate() {
            for bad in [f64::NAN, f64::INFINITY, -1.0] {
                let t = with_field(base, i, bad);
                let err = t.validate().unwrap_err();
                assert_eq!(err.parameter(), Some(*name), "{name} = {bad}");
            }
        }
        for name in [
            "b",
            "h",
            "rho",
            "R",
            "h0",
            "k_tread_n",
            "m_b",
            "k_bt",
            "I_b",
            "R_c",
            "k_by",
            "k_bgamma",
            "k_bpsi",
            "I_bx",
            "I_bz",
            "rim_half_width",
        ] {
            let i = names.iter().position(|n| n == &name).unwrap();
            assert!(with_field(base, i, 0.0).validate().is_err(), "{name} = 0");
        }
        for name in [
            "c_u",
            "c_v",
            "EI",
            "p0",
            "k_u",
            "zeta_bt",
            "k_tread_y",
            "zeta_by",
            "zeta_bpsi",
        ] {
            let i = names.iter().position(|n| n == &name).unwrap();
            with_field(base, i, 0.0).validate().unwrap();
        }
    }

    fn with_field(mut t: Tire, i: usize, value: f64) -> Tire {
        let slots: [&mut f64; 33] = [
            &mut t.b,
            &mut t.h,
            &mut t.rho,
            &mut t.r,
            &mut t.p0,
            &mut t.ei,
            &mut t.k_u,
            &mut t.k_v,
            &mut t.c_u,
            &mut t.c_v,
            &mut t.h0,
            &mut t.k_tread_n,
            &mut t.k_tread_t,
            &mut t.m_b,
            &mut t.k_bx,
            &mut t.k_bz,
            &mut t.k_bt,
            &mut t.i_b,
            &mut t.zeta_bx,
            &mut t.zeta_bz,
            &mut t.zeta_bt,
            &mut t.r_c,
            &mut t.tread_softening,
            &mut t.k_tread_y,
            &mut t.k_by,
            &mut t.k_bgamma,
            &mut t.k_bpsi,
            &mut t.i_bx,
            &mut t.i_bz,
            &mut t.zeta_by,
            &mut t.zeta_bgamma,
            &mut t.zeta_bpsi,
            &mut t.rim_half_width,
        ];
        *slots.into_iter().nth(i).unwrap() = value;
        t
    }
}
