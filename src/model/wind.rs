//! Along-track horizontal wind w(h) in the vertical plane, positive with the flight direction
//! (a tailwind), for the dispersed closed loop (beyond the paper: the reference and the gains
//! stay still-air designs). A campaign's profile (spec `[wind]`) is the sum of
//!
//! - a tabulated profile (altitude km, wind m/s), linear in altitude, held at its end values;
//! - a parametric jet stream: W exp(-4 ln 2 ((h - h_p) / T)^2), peak W at altitude h_p, T the
//!   full width at half maximum (the bell of the jet-stream maximum in design wind profiles);
//! - a discrete 1-cosine gust: (A / 2)(1 - cos(2 pi (h - h_0) / T)) for h_0 <= h <= h_0 + T,
//!   zero elsewhere: the gust shape of launch-vehicle design criteria (e.g. NASA-HDBK-1001,
//!   the "1-cosine" discrete gust), here in altitude, which the vehicle crosses once;
//!
//! with the table and the jet multiplied by a run's `wind_scale` (negative reverses them: head
//! for tail) and the jet's altitude, the gust's amplitude and altitude shifted per run.

use crate::num::{Kernels, Libm, Mask, Real};
use serde::{Deserialize, Serialize};

/// The most table points a profile holds (a fixed size keeps the settings `Copy` and the
/// shader's copy of the table in its globals).
pub const MAX_TABLE: usize = 32;

/// A campaign's wind profile. `Default` is still air.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindProfile {
    /// Points of the table in use (0: no table).
    pub table_len: usize,
    /// Table altitudes \[km\], increasing.
    pub table_alt_km: [f64; MAX_TABLE],
    /// Table winds \[m/s\].
    pub table_mps: [f64; MAX_TABLE],
    /// Jet peak \[m/s\] (0: no jet), its altitude \[km\] and full width at half maximum \[km\].
    pub jet_peak_mps: f64,
    pub jet_alt_km: f64,
    pub jet_fwhm_km: f64,
    /// Gust amplitude \[m/s\] (0: no gust), onset altitude \[km\] and thickness \[km\].
    pub gust_amplitude_mps: f64,
    pub gust_alt_km: f64,
    pub gust_thickness_km: f64,
}

impl Default for WindProfile {
    fn default() -> Self {
        WindProfile {
            table_len: 0,
            table_alt_km: [0.0; MAX_TABLE],
            table_mps: [0.0; MAX_TABLE],
            jet_peak_mps: 0.0,
            jet_alt_km: 12.0,
            jet_fwhm_km: 8.0,
            gust_amplitude_mps: 0.0,
            gust_alt_km: 10.0,
            gust_thickness_km: 1.0,
        }
    }
}

/// One run's wind dispersion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct WindRun {
    /// Factor on the table and the jet (1 = as specified; negative reverses the wind).
    pub scale: f64,
    /// Added to the jet's altitude \[km\].
    pub jet_alt_shift_km: f64,
    /// Added to the gust's amplitude \[m/s\] (a gust may appear in a run of a still profile).
    pub gust_amplitude_shift_mps: f64,
    /// Added to the gust's onset altitude \[km\].
    pub gust_alt_shift_km: f64,
}

impl Default for WindRun {
    fn default() -> Self {
        WindRun {
            scale: 1.0,
            jet_alt_shift_km: 0.0,
            gust_amplitude_shift_mps: 0.0,
            gust_alt_shift_km: 0.0,
        }
    }
}

/// 4 ln 2: the jet's bell has half its peak at +-T/2.
pub const JET_SHAPE: f64 = 4.0 * std::f64::consts::LN_2;

impl WindProfile {
    /// Whether the profile can blow at all (some run could see wind).
    pub fn is_still(&self) -> bool {
        self.table_len == 0 && self.jet_peak_mps == 0.0 && self.gust_amplitude_mps == 0.0
    }

    /// The tabulated wind at `h_km`, linear between points, held beyond the ends.
    pub fn table_at(&self, h_km: f64) -> f64 {
        let n = self.table_len;
        if n == 0 {
            return 0.0;
        }
        let (a, w) = (&self.table_alt_km[..n], &self.table_mps[..n]);
        // (NaN, the altitude of a state gone non-finite, takes the first value: the step is
        // rejected anyway.)
        if !(h_km > a[0]) {
            return w[0];
        }
        if h_km >= a[n - 1] {
            return w[n - 1];
        }
        let i = a.partition_point(|&x| x <= h_km) - 1;
        w[i] + (h_km - a[i]) / (a[i + 1] - a[i]) * (w[i + 1] - w[i])
    }

    /// The radius \[m\] at which run `run` enters its gust, about a planet of `radius` \[m\];
    /// +inf where the run has no gust (the altitude sum as the shader forms it).
    pub fn gust_onset_radius(&self, run: &WindRun, radius: f64) -> f64 {
        if self.gust_amplitude_mps + run.gust_amplitude_shift_mps == 0.0 {
            return f64::INFINITY;
        }
        radius + (self.gust_alt_km + run.gust_alt_shift_km) * 1e3
    }

    /// The wind of run `run` at altitude `h_km` \[m/s\], positive with the flight direction.
    pub fn at(&self, h_km: f64, run: &WindRun) -> f64 {
        let mut w = 0.0;
        if self.table_len > 0 {
            w += self.table_at(h_km);
        }
        if self.jet_peak_mps != 0.0 {
            let alt = self.jet_alt_km + run.jet_alt_shift_km;
            w += jet::<f64, Libm>(h_km, self.jet_peak_mps, alt, self.jet_fwhm_km);
        }
        w *= run.scale;
        let amp = self.gust_amplitude_mps + run.gust_amplitude_shift_mps;
        if amp != 0.0 {
            let alt = self.gust_alt_km + run.gust_alt_shift_km;
            w = with_gust::<f64, Libm>(w, h_km, amp, alt, self.gust_thickness_km);
        }
        w
    }
}

/// The jet's wind at `h_km` \[m/s\]: a bell of peak `peak` \[m/s\] at `alt_km` whose full width
/// at half maximum is `fwhm_km`, peak exp(-4 ln 2 u^2) with u = (h - alt) / fwhm.
#[inline(always)]
pub fn jet<R: Real, K: Kernels<R>>(h_km: R, peak: R, alt_km: R, fwhm_km: R) -> R {
    let u = (h_km - alt_km) / fwhm_km;
    peak * K::exp(R::splat(-JET_SHAPE) * u * u)
}

/// The wind `w` \[m/s\] at `h_km` with the 1-cosine gust of amplitude `amp` \[m/s\] added
/// within its layer: from `alt_km` to `alt_km + thickness_km`, amp (1 - cos(2 pi z)) / 2 with
/// z = (h - alt) / thickness.
#[inline(always)]
pub fn with_gust<R: Real, K: Kernels<R>>(w: R, h_km: R, amp: R, alt_km: R, thickness_km: R) -> R {
    let z = (h_km - alt_km) / thickness_km;
    let inside = z.ge(R::splat(0.0)).and(z.le(R::splat(1.0)));
    let cos = K::sin_cos(z * std::f64::consts::TAU).1;
    inside.select(w + R::splat(0.5) * amp * (R::splat(1.0) - cos), w)
}

/// The airflow the aerodynamics see: air-relative speed, the angle delta from the inertial to
/// the air-relative velocity (positive towards increasing gamma), its cosine and sine.
#[derive(Clone, Copy, Debug)]
pub struct Air<R> {
    pub speed: R,
    pub delta: R,
    pub cos_d: R,
    pub sin_d: R,
}

impl<R: Real> Air<R> {
    /// Still air: the air-relative velocity is the inertial one.
    #[inline(always)]
    pub fn still(v: R) -> Self {
        Air {
            speed: v,
            delta: R::splat(0.0),
            cos_d: R::splat(1.0),
            sin_d: R::splat(0.0),
        }
    }
}

/// The airflow the vehicle meets at speed `v` and flight-path angle gamma (its sine `sg` and
/// cosine `cg`) in the along-track wind `w`. With V ê_V the inertial velocity and the wind
/// w ê_h along the horizontal, ê_h = cos(gamma) ê_V - sin(gamma) ê_perp, so
///
///   V_air = (V - w cos gamma) ê_V + (w sin gamma) ê_perp,
///   V_a = |V_air|, delta = atan2(w sin gamma, V - w cos gamma),
///
/// the air-relative flight-path angle is gamma + delta and the angle of attack the
/// aerodynamics see is theta - gamma - delta. Zero airspeed (the wind carries the vehicle)
/// is guarded: delta = 0. No wind (w = 0) gives still air (V, 0, 1, 0) exactly.
#[inline(always)]
pub fn airflow<R: Real, K: Kernels<R>>(v: R, sg: R, cg: R, w: R) -> Air<R> {
    let ua = v - w * cg;
    let wa = w * sg;
    let va = (ua * ua + wa * wa).sqrt();
    let calm = w.eq(R::splat(0.0));
    let none = calm.or(va.gt(R::splat(AIRSPEED_MIN)).not());
    Air {
        speed: calm.select(v, va),
        delta: none.select(R::splat(0.0), K::atan2(wa, ua)),
        cos_d: none.select(R::splat(1.0), ua / va),
        sin_d: none.select(R::splat(0.0), wa / va),
    }
}

/// Below this airspeed \[m/s\] the air-relative direction is taken as the inertial one.
pub(crate) const AIRSPEED_MIN: f64 = 1e-9;

/// The aerodynamic force of lift L (perpendicular to the air-relative velocity, towards
/// increasing gamma) and drag D (against it) in the inertial flight-path frame of eq. 2.1:
/// (along V, perpendicular), rotated by delta: (-D cos d - L sin d, L cos d - D sin d).
#[inline(always)]
pub fn rotate_aero<R: Real>(lift: R, drag: R, air: &Air<R>) -> (R, R) {
    (
        -drag * air.cos_d - lift * air.sin_d,
        lift * air.cos_d - drag * air.sin_d,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::Libm;
    use std::f64::consts::FRAC_PI_2;

    /// The airflow at speed v, flight-path angle gamma, wind w, as a tuple (libm).
    fn airflow(v: f64, gamma: f64, w: f64) -> (f64, f64, f64, f64) {
        let (sg, cg) = gamma.sin_cos();
        let a = super::airflow::<f64, Libm>(v, sg, cg, w);
        (a.speed, a.delta, a.cos_d, a.sin_d)
    }

    fn rotate(lift: f64, drag: f64, cos_d: f64, sin_d: f64) -> (f64, f64) {
        let air = Air {
            speed: 0.0,
            delta: 0.0,
            cos_d,
            sin_d,
        };
        rotate_aero(lift, drag, &air)
    }

    #[test]
    fn airflow_by_hand() {
        // Level flight (gamma = 0) into a 20 m/s headwind: airspeed 120 m/s, no rotation.
        let (va, d, c, s) = airflow(100.0, 0.0, -20.0);
        assert!(
            (va - 120.0).abs() < 1e-12
                && d.abs() < 1e-15
                && (c - 1.0).abs() < 1e-15
                && s.abs() < 1e-15
        );
        // A 20 m/s tailwind: airspeed 80 m/s.
        assert!((airflow(100.0, 0.0, 20.0).0 - 80.0).abs() < 1e-12);
        // Vertical flight (gamma = 90 deg), 30 m/s tailwind: the air comes from ahead and
        // behind-below, V_a = sqrt(100^2 + 30^2), the air-relative path tilts forward of
        // vertical... away from the wind: gamma_a = 90 deg + atan(30/100).
        let (va, d, _, _) = airflow(100.0, FRAC_PI_2, 30.0);
        assert!((va - (100f64 * 100.0 + 900.0).sqrt()).abs() < 1e-9);
        assert!((d - (0.3f64).atan()).abs() < 1e-12, "{d}");
        // Still air is exact; zero airspeed is guarded.
        assert_eq!(airflow(123.4, 0.7, 0.0), (123.4, 0.0, 1.0, 0.0));
        let (va, d, c, s) = airflow(10.0, 0.0, 10.0);
        assert!(va.abs() < 1e-12 && d == 0.0 && c == 1.0 && s == 0.0);
    }

    #[test]
    fn aero_rotation_by_hand() {
        // No rotation: (-D, L).
        assert_eq!(rotate(3.0, 2.0, 1.0, 0.0), (-2.0, 3.0));
        // delta = 90 deg: drag points along -ê_perp, lift along -ê_V.
        let (a, p) = rotate(3.0, 2.0, 0.0, 1.0);
        assert!((a + 3.0).abs() < 1e-15 && (p + 2.0).abs() < 1e-15);
    }

    #[test]
    fn profiles_by_hand() {
        let mut p = WindProfile {
            table_len: 3,
            ..Default::default()
        };
        p.table_alt_km[..3].copy_from_slice(&[0.0, 10.0, 20.0]);
        p.table_mps[..3].copy_from_slice(&[0.0, 40.0, 10.0]);
        let run = WindRun::default();
        assert_eq!(p.at(5.0, &run), 20.0);
        assert_eq!(p.at(15.0, &run), 25.0);
        assert_eq!(p.at(30.0, &run), 10.0);
        assert_eq!(p.at(f64::NAN, &run), 0.0);
        assert_eq!(p.at(5.0, &WindRun { scale: -1.0, ..run }), -20.0);
        // Jet: the peak at its altitude, half of it FWHM/2 away.
        let j = WindProfile {
            jet_peak_mps: 50.0,
            jet_alt_km: 12.0,
            jet_fwhm_km: 8.0,
            ..Default::default()
        };
        assert!((j.at(12.0, &run) - 50.0).abs() < 1e-12);
        assert!((j.at(16.0, &run) - 25.0).abs() < 1e-12);
        // Gust: zero at onset and end, the full amplitude halfway.
        let g = WindProfile {
            gust_amplitude_mps: 9.0,
            gust_alt_km: 10.0,
            gust_thickness_km: 2.0,
            ..Default::default()
        };
        assert!(g.at(10.0, &run).abs() < 1e-12 && (g.at(11.0, &run) - 9.0).abs() < 1e-12);
        assert!(g.at(12.0, &run).abs() < 1e-12 && g.at(12.5, &run) == 0.0);
        assert!(WindProfile::default().is_still());
    }
}
