//! The shaders' physics, generated from the Rust model: each generic model function is
//! called on traced numbers (sym.rs) and written out as WGSL (emit.rs). The model is thus
//! written once, in Rust, for the scalar path, the lane engine, the solver's dual numbers
//! and the GPU; the hand-written WGSL (shaders/) keeps the kernels' skeleton: buffers, the
//! tables' cell readers (where a cell lies in the globals), the per-run loop, the step
//! machine.
//!
//! Two sources come out: `model_wgsl` (the atmosphere fit, Appendix A's aerodynamics, the
//! flight condition, the forces, the airflow, the wind's jet and gust, mass flow and the Iyy
//! fit: every kernel that evaluates the vehicle) and `closed_loop_wgsl` (the lookups of the
//! atmosphere, aerodynamic and pitch-inertia tables and of the gain schedule, the gain law, the
//! equations of motion, gravity, the pitch-mode bound, the semi-major axis, the maxima of
//! sim::peaks (their struct, their load and store, and sim::maxima::record), the record at
//! each separation, the error norm and the step rules). Each is written to shaders/generated/
//! for a reader, and a test keeps those files current; the engines build from the functions
//! here, not from the files. A table's lookup is traced as a call of the kernel's reader of
//! its cell (sym::trace_reading), whose numbers the Rust table lays out (`cells()`).
//!
//! What a generated function reads of the vehicle comes from the kernel: the run's scales in
//! `veh: Veh` and the stage's data through `stage_data(stage, SD_...)` (prelude.rs).
//!
//! The generated functions evaluate the Rust model's operations in the Rust model's order;
//! what the GPU still does its own way is the precision of the transcendentals and square
//! roots (f32, `Wgsl` and `Sym::sqrt`). Those round-off differences can take a step decision
//! (a gimbal crossing, a node interval's error estimate near 1) apart on the two sides, which
//! tests/gpu_parity.rs's tolerances for the default step control allow for.

mod emit;
mod sym;

use sym::Reader;
pub use sym::{Sym, SymMask, Wgsl};

use super::engine::{maxima_slots, separation_slots};
use crate::dynamics::full_rates_given;
use crate::guidance::law::{command_given, Command, LawConstants};
use crate::guidance::schedule::{values_in_cell, ScheduleValues, StageIndex};
use crate::model::aero_table::Coefficients;
use crate::model::definition::{AeroTables, AtmosphereModel, InertiaTables, Planet};
use crate::model::vehicle::{flight_condition, forces_given, FlightCondition};
use crate::model::wind::{airflow, jet, with_gust, Air};
use crate::model::{atmosphere, Forces, StageVehicle};
use crate::sim::closed_loop::Eval;
use crate::sim::maxima::{record, time_beyond};
use crate::sim::ordinary::{controlled_step, Events, Ordinary, StepRules};
use crate::sim::peaks::{Peaks, Samples};
use crate::sim::separation::{at_separation, AtSeparation};
use crate::sim::step::{finite_norm, step_factor};
use emit::{function, struct_def, Returns};
use std::sync::OnceLock;

/// A struct of the model as a WGSL struct of the same name's fields: read from a parameter
/// (`input`), or returned (`fields`). The struct literal lists every Rust field, so a field
/// added in Rust fails to compile here until the WGSL gets it too.
trait Traced: Sized {
    /// The WGSL struct's name.
    const WGSL: &'static str;
    const FIELDS: &'static [&'static str];
    /// Every field read from the WGSL value `param`.
    fn input(param: &str) -> Self;
    fn fields(&self) -> Vec<(&'static str, Sym)>;
}

macro_rules! traced {
    ($ty:ident, $wgsl:literal, [$($f:ident),* $(,)?]) => {
        impl Traced for $ty<Sym> {
            const WGSL: &'static str = $wgsl;
            const FIELDS: &'static [&'static str] = &[$(stringify!($f)),*];
            fn input(param: &str) -> Self {
                $ty { $($f: Sym::input(format!("{param}.{}", stringify!($f)))),* }
            }
            fn fields(&self) -> Vec<(&'static str, Sym)> {
                self.named()
            }
        }
        impl<R: Copy> $ty<R> {
            /// Every field by name, in the WGSL struct's order.
            fn named(&self) -> Vec<(&'static str, R)> {
                vec![$((stringify!($f), self.$f)),*]
            }
        }
    };
}

traced!(
    Coefficients,
    "Aero",
    [cl, cd, cm, outside, clamp_below_qbar]
);
traced!(
    FlightCondition,
    "Condition",
    [sound_speed, density, pressure, mach, qbar, alpha, alpha_deg]
);
traced!(
    Forces,
    "Forces",
    [
        sound_speed,
        density,
        pressure,
        mach,
        qbar,
        cl,
        cd,
        cm,
        thrust,
        lift,
        drag,
        moment,
        alpha,
        outside
    ]
);
traced!(Air, "Air", [speed, delta, cos_d, sin_d]);
traced!(
    ScheduleValues,
    "Sv",
    [
        r,
        v,
        gamma,
        theta,
        beta,
        k_btheta,
        k_bq,
        k_br,
        k_bv,
        k_bgamma,
        k_thetar,
        k_thetav,
        k_thetagamma,
        q_ref
    ]
);
traced!(Command, "Command", [beta, theta_cmd, k_theta, k_q]);

fn struct_of<T: Traced>() -> String {
    struct_def(T::WGSL, T::FIELDS)
}

fn returns<T: Traced>(v: &T) -> Returns<'static> {
    Returns::Struct(T::WGSL, v.fields())
}

/// `f` traced over inputs it builds itself, written as the WGSL function `name(params)`.
fn generate(name: &str, params: &[(&str, &str)], f: impl FnOnce() -> Returns<'static>) -> String {
    let (ret, nodes) = sym::trace(f);
    function(name, params, &ret, &nodes)
}

/// The planet the traced vehicle carries: never read by a generated function (the kernels
/// pass the planet's numbers in); NaN, so that a read would fail to emit.
static UNTRACED_PLANET: Planet = Planet {
    radius: f64::NAN,
    g0: f64::NAN,
    mu: f64::NAN,
};
static PAPER_ATMOSPHERE: AtmosphereModel = AtmosphereModel::Paper;
static NO_AERO_TABLES: AeroTables = AeroTables {
    tables: Vec::new(),
    appendix_a: true,
};
static NO_INERTIA_TABLES: InertiaTables = InertiaTables {
    tables: Vec::new(),
    linear: true,
};

/// `stage_data(stage, SD_<field>)`, for a field of prelude::STAGE_FIELDS.
fn stage_data(field: &str) -> Sym {
    assert!(
        super::prelude::STAGE_FIELDS.contains(&field),
        "{field} is not a stage field"
    );
    Sym::input(format!("stage_data(stage, SD_{field})"))
}

/// The vehicle in its stage as the kernels hold it (`veh: Veh`, `stage: u32`), in the order
/// `Vehicle::in_stage` computes it.
fn stage_vehicle() -> StageVehicle<Sym> {
    let veh = |f: &str| Sym::input(format!("veh.{f}"));
    StageVehicle {
        iyy_scale: veh("iyy"),
        cl_scale: veh("cl"),
        cd_factor: stage_data("DRAG_FACTOR") * veh("cd"),
        cm_scale: veh("cm"),
        density_scale: veh("dens"),
        tvac: stage_data("TVAC") * veh("ts"),
        engines: stage_data("ENGINES"),
        mass_flow: Sym::input("mass_flow(veh, stage)"),
        arm: veh("arm"),
        exit_area: stage_data("EXIT_AREA"),
        s_ref: stage_data("S_REF"),
        cbar: stage_data("CBAR"),
        iyy_per_mass: stage_data("IYY_PER_MASS"),
        iyy_b: stage_data("IYY_B"),
        iyy_table: stage_data("IYY_OFF"),
        aero: stage_data("AERO_OFF"),
        cm_slope_per_mach: stage_data("CM_SLOPE_PER_MACH"),
        cm_slope_0: stage_data("CM_SLOPE_0"),
        planet: &UNTRACED_PLANET,
        atmosphere: &PAPER_ATMOSPHERE,
        aero_tables: &NO_AERO_TABLES,
        inertia_tables: &NO_INERTIA_TABLES,
    }
}

const VEH: [(&str, &str); 2] = [("veh", "Veh"), ("stage", "u32")];

fn state(param: &str) -> [Sym; 7] {
    std::array::from_fn(|i| Sym::input(format!("{param}[{i}]")))
}

fn header(what: &str) -> String {
    format!(
        "// Generated by ascentmc::gpu::codegen from {what}. Do not edit: change the Rust, and \
        `ASCENTMC_WRITE_SHADERS=1 cargo test --lib codegen` rewrites this file.\n"
    )
}

/// The vehicle's model in WGSL (after the prelude and `alias R`; the kernel defines `Veh`,
/// `stage_data` and the transcendentals of shaders/model.wgsl).
pub fn model_wgsl() -> &'static str {
    static SRC: OnceLock<String> = OnceLock::new();
    SRC.get_or_init(|| {
        let one = |name: &str, arg: &str, f: fn(Sym) -> Sym| {
            generate(name, &[(arg, "R")], || Returns::Value(f(Sym::input(arg))))
        };
        [
            header("src/model (atmosphere, aero, vehicle, wind, propulsion)"),
            struct_of::<Coefficients<Sym>>(),
            struct_of::<FlightCondition<Sym>>(),
            struct_of::<Forces<Sym>>(),
            struct_of::<Air<Sym>>(),
            one("sound_speed_r", "h_km", atmosphere::sound_speed),
            one("density_r", "h_km", atmosphere::density_with::<Sym, Wgsl>),
            generate("aero_appendix_a", &[("mach", "R"), ("a_d", "R")], || {
                returns(&crate::model::aero::appendix_a::<Sym, Wgsl>(
                    Sym::input("mach"),
                    Sym::input("a_d"),
                ))
            }),
            generate("mass_flow", &VEH, || {
                Returns::Value(crate::model::propulsion::mass_flow(
                    stage_data("ENGINES"),
                    stage_data("TVAC") * Sym::input("veh.ts"),
                    stage_data("EXHAUST_VELOCITY") * Sym::input("veh.es"),
                ))
            }),
            generate(
                "flight_condition",
                &[
                    VEH[0],
                    VEH[1],
                    ("rho", "R"),
                    ("sound_speed", "R"),
                    ("speed", "R"),
                    ("alpha", "R"),
                ],
                || {
                    returns(&flight_condition(
                        &stage_vehicle(),
                        Sym::input("rho"),
                        Sym::input("sound_speed"),
                        Sym::input("speed"),
                        Sym::input("alpha"),
                    ))
                },
            ),
            generate(
                "forces_given",
                &[VEH[0], VEH[1], ("fc", "Condition"), ("c", "Aero")],
                || {
                    returns(&forces_given(
                        &stage_vehicle(),
                        &FlightCondition::input("fc"),
                        &Coefficients::input("c"),
                    ))
                },
            ),
            generate(
                "airflow",
                &[("vel", "R"), ("sg", "R"), ("cg", "R"), ("w", "R")],
                || {
                    returns(&airflow::<Sym, Wgsl>(
                        Sym::input("vel"),
                        Sym::input("sg"),
                        Sym::input("cg"),
                        Sym::input("w"),
                    ))
                },
            ),
            generate(
                "jet_wind",
                &[
                    ("h_km", "R"),
                    ("peak", "R"),
                    ("alt_km", "R"),
                    ("fwhm_km", "R"),
                ],
                || {
                    let i = |s: &str| Sym::input(s);
                    Returns::Value(jet::<Sym, Wgsl>(
                        i("h_km"),
                        i("peak"),
                        i("alt_km"),
                        i("fwhm_km"),
                    ))
                },
            ),
            generate(
                "with_gust",
                &[
                    ("w", "R"),
                    ("h_km", "R"),
                    ("amp", "R"),
                    ("alt_km", "R"),
                    ("thickness_km", "R"),
                ],
                || {
                    let i = |s: &str| Sym::input(s);
                    Returns::Value(with_gust::<Sym, Wgsl>(
                        i("w"),
                        i("h_km"),
                        i("amp"),
                        i("alt_km"),
                        i("thickness_km"),
                    ))
                },
            ),
            generate("iyy_fit", &[("stage", "u32"), ("m", "R")], || {
                Returns::Value(crate::model::vehicle::iyy_fit(
                    &stage_vehicle(),
                    Sym::input("m"),
                ))
            }),
        ]
        .join("\n")
    })
}

/// The closed loop's law, equations of motion and pitch-mode bound in WGSL (after
/// `model_wgsl`).
pub fn closed_loop_wgsl() -> &'static str {
    static SRC: OnceLock<String> = OnceLock::new();
    SRC.get_or_init(|| {
        [
            header(
                "src/model's tables, src/guidance/schedule.rs, src/guidance/law.rs, \
                src/dynamics.rs, src/model/mod.rs, src/sim/closed_loop.rs, src/model/orbit.rs, \
                src/sim/peaks.rs, src/sim/maxima.rs, src/sim/separation.rs, \
                src/sim/ordinary.rs, src/sim/step.rs and src/model/knots.rs",
            ),
            struct_of::<ScheduleValues<Sym>>(),
            struct_of::<Command<Sym>>(),
            generate(
                "command_given",
                &[
                    ("s", "Sv"),
                    ("x", "array<R, 7>"),
                    ("alpha_switch", "bool"),
                    ("tau_p", "R"),
                    ("attitude_limit", "R"),
                    ("pitch_rate_reference", "bool"),
                ],
                || {
                    let k = LawConstants {
                        tau_p: Sym::input("tau_p"),
                        attitude_limit: Sym::input("attitude_limit"),
                        q_ref: SymMask::input("pitch_rate_reference"),
                    };
                    returns(&command_given(
                        &ScheduleValues::input("s"),
                        &state("x"),
                        SymMask::input("alpha_switch"),
                        &k,
                    ))
                },
            ),
            generate(
                "full_rates_given",
                &[
                    VEH[0],
                    VEH[1],
                    ("f", "Forces"),
                    ("g", "R"),
                    ("iyy", "R"),
                    ("x", "array<R, 7>"),
                    ("sg", "R"),
                    ("cg", "R"),
                    ("beta", "R"),
                    ("air", "Air"),
                ],
                || {
                    let d = full_rates_given::<Sym, Sym, Wgsl>(
                        &stage_vehicle(),
                        &Forces::input("f"),
                        Sym::input("g"),
                        Sym::input("iyy"),
                        &state("x"),
                        (Sym::input("sg"), Sym::input("cg")),
                        Sym::input("beta"),
                        &Air::input("air"),
                    );
                    Returns::Array(d.to_vec())
                },
            ),
            maxima_struct(),
            maxima_io(),
            record_maxima("record_dense", true),
            record_maxima("record_sparse", false),
            separation_record(),
            step_rules(),
            table_lookups(),
            pitch_mode(),
            generate("gravity", &[("r", "R")], || {
                Returns::Value(crate::model::gravity_at(
                    Sym::input("globals[G_RE]"),
                    Sym::input("globals[G_G0]"),
                    Sym::input("r"),
                ))
            }),
            generate("hermite_weights", &[("t", "R")], || {
                Returns::Array(crate::model::knots::hermite_weights(Sym::input("t")).to_vec())
            }),
            generate(
                "semi_major_axis",
                &[("mu", "R"), ("r", "R"), ("v", "R")],
                || {
                    Returns::Value(crate::model::orbit::semi_major_axis(
                        Sym::input("mu"),
                        Sym::input("r"),
                        Sym::input("v"),
                    ))
                },
            ),
        ]
        .join("\n")
    })
}

/// `f` traced with its table lookups read by the kernel's `readers` (sym::trace_reading),
/// written as the WGSL function `name(params)`.
fn generate_reading(
    name: &str,
    params: &[(&str, &str)],
    readers: &[Reader],
    f: impl FnOnce() -> Returns<'static>,
) -> String {
    let (ret, nodes) = sym::trace_reading(readers, f);
    function(name, params, &ret, &nodes)
}

/// The kernel's reader `function` of a cell in the globals.
const fn in_globals(function: &'static str) -> Reader {
    Reader {
        function,
        buffer: "globals",
    }
}

/// The kernel's reader of a schedule interval's cell (in the schedule buffer).
const SCHEDULE_CELL: Reader = Reader {
    function: "sched_cell",
    buffer: "sched",
};

/// guidance::schedule::values_in_cell at mass `m` of the stage whose `n_f` nodes (from
/// `m_first` over the mass span `m_span`) are at `off_f` in the schedule buffer.
fn traced_schedule_values() -> ScheduleValues<Sym> {
    let n = Sym::input("n_f");
    let ix = StageIndex {
        first_row: <Sym as crate::num::Real>::splat(f64::NAN),
        last_interval: n - 2.0,
        m_first: Sym::input("m_first"),
        m_span: Sym::input("m_span"),
        intervals: n - 1.0,
    };
    values_in_cell(&ix, [Sym::input("off_f"), n], Sym::input("m"))
}

/// The tables' lookups, each from the cell its reader in the kernel finds (the cell's
/// numbers as the Rust table lays them out in the globals): `atm_table(h_km)`, the density
/// and speed of sound of model::atmosphere_table; `aero_table(off_f, mach, a_d) -> Aero`, the
/// coefficients of model::aero_table of the table at `off_f`; `iyy_table(off_f, m)`, the pitch
/// inertia of model::pitch_inertia of the table at `off_f`, before the run's scale.
fn table_lookups() -> String {
    static ONE_TABLE: InertiaTables = InertiaTables {
        tables: Vec::new(),
        linear: false,
    };
    let atm = generate_reading(
        "atm_table",
        &[("h_km", "R")],
        &[in_globals("atm_cell")],
        || {
            // The lookup reads only the cell (the table's own numbers are the kernel's).
            let t = crate::model::atmosphere_table::AtmosphereTable::from_samples(
                &[0.0, 1.0],
                &[1.0, 1.0],
                &[1.0, 1.0],
            );
            let (rho, a) = t.density_and_sound::<Sym, Wgsl>(Sym::input("h_km"));
            Returns::Array(vec![rho, a])
        },
    );
    let aero = generate_reading(
        "aero_table",
        &[("off_f", "R"), ("mach", "R"), ("a_d", "R")],
        &[in_globals("aero_cell")],
        || returns(&NO_AERO_TABLES.at(Sym::input("off_f"), Sym::input("mach"), Sym::input("a_d"))),
    );
    let iyy = generate_reading(
        "iyy_table",
        &[("off_f", "R"), ("m", "R")],
        &[in_globals("iyy_cell")],
        || {
            let none = <Sym as crate::num::Real>::splat(f64::NAN);
            Returns::Value(ONE_TABLE.at(Sym::input("off_f"), Sym::input("m"), none))
        },
    );
    // The schedule: `schedule_values(off_f, n_f, m_first, m_span, m) -> Sv` of the stage whose
    // n_f nodes (from m_first over a mass span m_span) are at off_f in the schedule buffer.
    let schedule = generate_reading(
        "schedule_values",
        &[
            ("off_f", "R"),
            ("n_f", "R"),
            ("m_first", "R"),
            ("m_span", "R"),
            ("m", "R"),
        ],
        &[SCHEDULE_CELL],
        || returns(&traced_schedule_values()),
    );
    [atm, aero, iyy, schedule].join("\n")
}

/// sim::closed_loop::pitch_mode_at as the WGSL `pitch_mode_at(veh, stage, f, iyy, k_theta,
/// k_q) -> Mode`: the pitch loop's speed bound `rho` and least decay rate `sigma` of the
/// vehicle in its stage at the forces `f`.
fn pitch_mode() -> String {
    let mut s = struct_def("Mode", &["rho", "sigma"]);
    s.push('\n');
    s.push_str(&generate(
        "pitch_mode_at",
        &[
            VEH[0],
            VEH[1],
            ("f", "Forces"),
            ("iyy", "R"),
            ("k_theta", "R"),
            ("k_q", "R"),
        ],
        || {
            let (rho, sigma) = crate::sim::closed_loop::pitch_mode_at(
                &stage_vehicle(),
                &Forces::input("f"),
                Sym::input("iyy"),
                Sym::input("k_theta"),
                Sym::input("k_q"),
            );
            Returns::Struct("Mode", vec![("rho", rho), ("sigma", sigma)])
        },
    ));
    s
}

/// The maxima and the dense peaks' samples of sim::peaks as the WGSL struct `Maxima`, one
/// field each by its Rust name (a name both had would not compile).
fn maxima_struct() -> String {
    let names: Vec<&str> = maxima_slots().iter().map(|(f, _)| *f).collect();
    struct_def("Maxima", &names)
}

/// `load_maxima(base)` and `store_maxima(base, m)`: the `Maxima` of a run from and to its
/// slots of the state buffer (gpu::engine::state_layout).
fn maxima_io() -> String {
    let slots = maxima_slots();
    let mut s = String::from("fn load_maxima(base: u32) -> Maxima {\n    var m: Maxima;\n");
    for (f, slot) in slots {
        s.push_str(&format!("    m.{f} = state[si(base, {slot})];\n"));
    }
    s.push_str("    return m;\n}\n\nfn store_maxima(base: u32, m: Maxima) {\n");
    for (f, slot) in slots {
        s.push_str(&format!("    state[si(base, {slot})] = m.{f};\n"));
    }
    s.push_str("}\n");
    s
}

/// The evaluation a kernel's `Deriv` named `k` holds; what Deriv does not carry is NaN, so
/// that a read would fail to emit.
fn eval_of_deriv(k: &str) -> Eval<Sym> {
    let f = |f: &str| Sym::input(format!("{k}.{f}"));
    let none = <Sym as crate::num::Real>::splat(f64::NAN);
    Eval {
        d: state(&format!("{k}.d")),
        beta: f("beta"),
        beta_cmd: f("beta_cmd"),
        theta_cmd: none,
        qbar: f("qbar"),
        alpha: f("alpha"),
        rho: f("rho"),
        sigma: f("sigma"),
        to_node: none,
        outside: f("outside"),
    }
}

/// sim::separation's record as the WGSL struct `AtSep`, `at_separation(t, x, k, radius)` from
/// sim::separation::at_separation, and `store_separation(base, k, s)`, which writes the
/// record of separation `k` (from 0) to its slots of the state buffer.
fn separation_record() -> String {
    let names: Vec<&str> = AtSeparation::NONE.named().iter().map(|(f, _)| *f).collect();
    let mut s = struct_def("AtSep", &names);
    s.push('\n');
    s.push_str(&generate(
        "at_separation",
        &[
            ("t", "R"),
            ("x", "array<R, 7>"),
            ("k", "Deriv"),
            ("radius", "R"),
        ],
        || {
            let a = at_separation(
                Sym::input("t"),
                &state("x"),
                &eval_of_deriv("k"),
                Sym::input("radius"),
            );
            Returns::Struct("AtSep", a.named())
        },
    ));
    s.push_str("\nfn store_separation(base: u32, k: u32, s: AtSep) {\n");
    for (k, slots) in separation_slots().iter().enumerate() {
        let cond = if k == 0 { "if" } else { "} else if" };
        s.push_str(&format!("    {cond} (k == {k}u) {{\n"));
        for (f, slot) in slots {
            s.push_str(&format!("        state[si(base, {slot})] = s.{f};\n"));
        }
    }
    s.push_str("    }\n}\n");
    s
}

/// sim::step's error norm of a finite estimate as the WGSL `error_norm(x, xn, k4, k5, h)`
/// (the tolerances from the globals), sim::step::step_factor as `step_factor(err)`, sim::maxima::time_beyond as
/// `time_beyond(b0, b1, h)` at the gimbal limit of the globals, and sim::ordinary::
/// controlled_step as the WGSL `controlled_step(h, x, t, h_ctrl, k, tn,
/// t_stage, last, gust_r) -> Stepped`: the step under step control from the longest `h` at
/// the state `x` and time `t`, with the error control's proposal `h_ctrl`, the evaluation `k`
/// there, the time `tn` to the schedule's next node, the next staging's time `t_stage`, `last`
/// 1 in the last stage and the gust's onset radius `gust_r`; the rules' numbers from the
/// globals. `Stepped.cut` is 1 where the step was cut short to end on the node, else 0.
fn step_rules() -> String {
    let mut s = struct_def("Stepped", &["h", "cut"]);
    s.push('\n');
    s.push_str(&generate(
        "error_norm",
        &[
            ("x", "array<R, 7>"),
            ("xn", "array<R, 7>"),
            ("k4", "array<R, 7>"),
            ("k5", "array<R, 7>"),
            ("h", "R"),
        ],
        || {
            // sim::step::error_norm's estimate h/6 (k4 - k5), finite where the kernel asks.
            let h6 = Sym::input("h") / 6.0;
            let (k4, k5) = (state("k4"), state("k5"));
            let e: [Sym; 7] = std::array::from_fn(|i| h6 * (k4[i] - k5[i]));
            let atol: [Sym; 7] =
                std::array::from_fn(|i| Sym::input(format!("globals[G_ATOL_0 + {i}u]")));
            Returns::Value(finite_norm(
                &atol,
                Sym::input("globals[G_RTOL]"),
                &state("x"),
                &state("xn"),
                &e,
            ))
        },
    ));
    s.push('\n');
    s.push_str(&generate("step_factor", &[("err", "R")], || {
        Returns::Value(step_factor(Sym::input("err")))
    }));
    s.push('\n');
    s.push_str(&generate(
        "time_beyond",
        &[("b0", "R"), ("b1", "R"), ("h", "R")],
        || {
            Returns::Value(time_beyond(
                Sym::input("globals[G_GIMBAL_LIMIT]"),
                Sym::input("b0"),
                Sym::input("b1"),
                Sym::input("h"),
            ))
        },
    ));
    s.push('\n');
    s.push_str(&generate(
        "controlled_step",
        &[
            ("h", "R"),
            ("x", "array<R, 7>"),
            ("t", "R"),
            ("h_ctrl", "R"),
            ("k", "Deriv"),
            ("tn", "R"),
            ("t_stage", "R"),
            ("last", "R"),
            ("gust_r", "R"),
        ],
        || {
            // What the rules do not read is NaN: a read would fail to emit.
            let none = || <Sym as crate::num::Real>::splat(f64::NAN);
            let o = Ordinary {
                x: state("x"),
                t: Sym::input("t"),
                h_ctrl: Sym::input("h_ctrl"),
                steps: none(),
                rejected: none(),
                rhs: none(),
                max_err: none(),
                sat: none(),
                peaks: Peaks::from_fn(|_| none()),
                samples: Samples::from_fn(|_| none()),
            };
            let k1 = Eval {
                to_node: Sym::input("tn"),
                ..eval_of_deriv("k")
            };
            let ev = Events {
                t_switch: none(),
                t_stage: Sym::input("t_stage"),
                last: Sym::input("last"),
                gust_r: Sym::input("gust_r"),
            };
            let rules = StepRules {
                stiffness_factor: Sym::input("globals[G_STIFF]"),
                min_step: Sym::input("globals[G_MIN_STEP]"),
                gust_thickness: Sym::input("globals[G_GUST_THICK]") * 1e3,
                land_on_nodes: SymMask::input("(globals[G_LAND_ON_NODES] > R(0.5))"),
                mu: Sym::input("globals[G_MU]"),
                a_f: Sym::input("globals[G_A_F]"),
            };
            let (h, cut) = controlled_step(Sym::input("h"), &o, &k1, &ev, &rules);
            let one = <Sym as crate::num::Real>::splat(1.0);
            let zero = <Sym as crate::num::Real>::splat(0.0);
            Returns::Struct(
                "Stepped",
                vec![
                    ("h", h),
                    ("cut", <Sym as crate::num::Real>::select(cut, one, zero)),
                ],
            )
        },
    ));
    s
}

/// sim::maxima::record at the time `t` and state `x` of a run whose evaluation there is
/// `k: Deriv`, with (`dense`) or without the dense peaks: the `Maxima` after the sample.
fn record_maxima(name: &str, dense: bool) -> String {
    generate(
        name,
        &[
            ("mx", "Maxima"),
            ("t", "R"),
            ("x", "array<R, 7>"),
            ("k", "Deriv"),
            ("dq_end", "R"),
        ],
        || {
            let mut p = Peaks::from_fn(|f| Sym::input(format!("mx.{f}")));
            let mut sm = Samples::from_fn(|f| Sym::input(format!("mx.{f}")));
            let e = eval_of_deriv("k");
            record::<Sym, Wgsl>(
                &mut p,
                &mut sm,
                <SymMask as crate::num::Mask>::splat(true),
                Sym::input("t"),
                &state("x"),
                &e,
                Sym::input("dq_end"),
                (Sym::input("globals[G_RE]"), Sym::input("globals[G_G0]")),
                dense,
            );
            let mut fields = p.named();
            fields.extend(sm.named());
            Returns::Struct("Maxima", fields)
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::Real;

    /// Where each generated source is kept for a reader, relative to the repository.
    /// A generated source: its function.
    type Source = fn() -> &'static str;
    const FILES: [(&str, Source); 2] = [
        ("shaders/generated/model.wgsl", model_wgsl),
        ("shaders/generated/closed_loop.wgsl", closed_loop_wgsl),
    ];

    /// The files in shaders/generated/ are what the Rust model generates today
    /// (`ASCENTMC_WRITE_SHADERS=1` rewrites them).
    #[test]
    fn generated_shaders_are_current() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let write = std::env::var("ASCENTMC_WRITE_SHADERS").is_ok_and(|v| v == "1");
        for (path, src) in FILES {
            let path = root.join(path);
            if write {
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                std::fs::write(&path, src()).unwrap();
            }
            let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
            assert!(
                on_disk == src(),
                "{} is not what the Rust model generates: run \
                ASCENTMC_WRITE_SHADERS=1 cargo test --lib codegen",
                path.display()
            );
        }
    }

    /// A traced function is the f64 function: the tape, evaluated in f64, gives the Rust
    /// model's value bit for bit (the tracer records the same operations in the same order).
    #[test]
    fn a_traced_function_evaluates_to_the_rust_one() {
        for h in [0.0, 12.5, 47.0, 99.9, 150.0, 171.0] {
            let (out, nodes) =
                sym::trace(|| atmosphere::density_with::<Sym, Wgsl>(Sym::input("h")));
            let v = sym::evaluate(&nodes, out, &|_| h);
            assert_eq!(v.to_bits(), atmosphere::density(h).to_bits(), "h = {h}");
        }
    }

    /// The vehicle's model as generated is the Rust model: the traced flight condition,
    /// forces and 7-state rates of a dispersed vehicle in stage 2, evaluated in f64, are what
    /// the CPU engines compute, bit for bit, field by field.
    #[test]
    fn the_traced_forces_and_rates_are_the_rust_ones_bit_for_bit() {
        use crate::gpu::prelude::{stages_values, TableOffsets, STAGE_FIELDS};
        use crate::model::{Stage, Vehicle};
        use crate::num::Libm;
        let veh = Vehicle {
            cl_scale: 1.1,
            cd_scale: 0.9,
            cm_scale: 1.05,
            density_scale: 0.97,
            thrust_scale: 1.01,
            exhaust_velocity_scale: 0.99,
            iyy_scale: 1.2,
            ..Vehicle::default()
        };
        let stage = Stage::at(1);
        let sv = veh.in_stage(stage);
        let sd = stages_values(veh.def, &TableOffsets::default());
        let (r, speed) = (sv.planet.radius + 41e3, 1234.5);
        let x = [r, 0.01, speed, 0.4, 3.1e5, 0.431, -0.002];
        let alpha = x[5] - x[3];
        let sc = (x[3].sin(), x[3].cos());
        let beta = 0.012;
        let atm = crate::model::atmosphere::Atmosphere::at::<Libm>((r - sv.planet.radius) * 1e-3);
        let f = crate::model::vehicle::forces::<f64, f64, Libm>(&sv, r, speed, alpha);
        let (d, _) =
            crate::dynamics::full_rates::<f64, f64, Libm>(&sv, &x, sc, beta, &Air::still(speed));
        let value = |name: &str| -> f64 {
            if let Some(field) = name
                .strip_prefix("stage_data(stage, SD_")
                .and_then(|n| n.strip_suffix(')'))
            {
                let i = STAGE_FIELDS.iter().position(|n| *n == field).unwrap();
                return sd[stage.index() * STAGE_FIELDS.len() + i];
            }
            if let Some(i) = name.strip_prefix("x[").and_then(|n| n.strip_suffix(']')) {
                return x[i.parse::<usize>().unwrap()];
            }
            match name {
                "veh.cl" => veh.cl_scale,
                "veh.cd" => veh.cd_scale,
                "veh.cm" => veh.cm_scale,
                "veh.dens" => veh.density_scale,
                "veh.ts" => veh.thrust_scale,
                "veh.es" => veh.exhaust_velocity_scale,
                "veh.iyy" => veh.iyy_scale,
                "veh.arm" => veh.moment_arm,
                "mass_flow(veh, stage)" => veh.mass_flow(stage),
                "rho" => atm.density,
                "a" => atm.sound_speed,
                "speed" => speed,
                "alpha" => alpha,
                "g" => crate::model::gravity(sv.planet, r),
                "iyy" => veh.iyy(stage, x[4]),
                "sg" => sc.0,
                "cg" => sc.1,
                "beta" => beta,
                "air.speed" => speed,
                "air.delta" | "air.sin_d" => 0.0,
                "air.cos_d" => 1.0,
                other => panic!("no value for {other}"),
            }
        };
        let (fields, nodes) = sym::trace(|| {
            let v = stage_vehicle();
            let i = |s: &str| Sym::input(s);
            let fc = flight_condition(&v, i("rho"), i("a"), i("speed"), i("alpha"));
            let c = crate::model::aero::appendix_a::<Sym, Wgsl>(fc.mach, fc.alpha_deg);
            let forces = forces_given(&v, &fc, &c);
            let x = state("x");
            let air = Air::input("air");
            let d = full_rates_given::<Sym, Sym, Wgsl>(
                &v,
                &forces,
                i("g"),
                i("iyy"),
                &x,
                (i("sg"), i("cg")),
                i("beta"),
                &air,
            );
            (forces.fields(), d)
        });
        let rust = f.named().into_iter().map(|(_, v)| v);
        for ((name, s), want) in fields.0.iter().zip(rust) {
            let got = sym::evaluate(&nodes, *s, &value);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "{name}: {got} against {want}"
            );
        }
        for (k, (s, want)) in fields.1.iter().zip(d).enumerate() {
            // The traced rates read forces from the trace's own forces: the same numbers.
            let got = sym::evaluate(&nodes, *s, &value);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "d[{k}]: {got} against {want}"
            );
        }
    }

    /// The expansion the shaders evaluate the speed of sound in is the same polynomial.
    #[test]
    fn a_shifted_polynomial_is_the_same_polynomial() {
        use crate::model::constants::{SOUND_C, SOUND_HOLD_KM};
        let centre = SOUND_HOLD_KM / 2.0;
        let d = sym::taylor_shift(&SOUND_C, centre);
        for i in 0..=32 {
            let h = i as f64 * 5.0;
            let direct: f64 = (0..7).map(|k| SOUND_C[k] * h.powi(k as i32)).sum();
            let shifted: f64 = (0..7).map(|k| d[k] * (h - centre).powi(k as i32)).sum();
            assert!(
                (direct - shifted).abs() < 1e-12,
                "h={h}: {direct} vs {shifted}"
            );
        }
    }

    /// A traced table lookup is the Rust one bit for bit, its cell read where the Rust table
    /// lays it out: a pitch-inertia table's and the gain schedule's, evaluated in f64 from
    /// their `cells()`, are what the CPU engines compute, inside and outside the knots.
    #[test]
    fn traced_lookups_read_the_rust_tables_cells_bit_for_bit() {
        use crate::guidance::schedule::{Cursor, ScheduleRows};
        use crate::model::pitch_inertia::InertiaTable;
        let interval = |u: f64, last: usize| (u.floor().max(0.0) as usize).min(last);
        // Which number `k` of the cell an input `reader[k]` of the tape is.
        let number = |input: &str, reader: &str| -> usize {
            input[reader.len() + 1..input.len() - 1].parse().unwrap()
        };
        let knots = [1.0e5, 2.5e5, 6.0e5, 1.1e6];
        let t = InertiaTable::from_samples(&knots, &[2.0e6, 3.1e6, 5.5e6, 9.0e6]);
        let cells: Vec<_> = t.cells().collect();
        let one = InertiaTables {
            tables: Vec::new(),
            linear: false,
        };
        let (out, nodes) = sym::trace_reading(&[in_globals("iyy_cell")], || {
            one.at(Sym::input("off"), Sym::input("m"), Sym::splat(f64::NAN))
        });
        for m in [5.0e4, 1.0e5, 3.3e5, 6.0e5, 9.9e5, 1.1e6, 1.3e6] {
            let i = interval(knots.partition_point(|k| *k <= m) as f64 - 1.0, 2);
            let got = sym::evaluate(&nodes, out, &|name| match name {
                "m" => m,
                "off" => 0.0,
                part => cells[i][number(part, "iyy_cell")],
            });
            assert_eq!(got.to_bits(), t.value(m).to_bits(), "Iyy at m = {m}");
        }
        let sched = crate::sim::lanes::tests_support::schedule();
        let rows = ScheduleRows::new(&sched);
        let st = &sched.stages[1];
        let (mass, n) = (st.mass(), st.len());
        let cells: Vec<_> = st.cells().collect();
        let (fields, nodes) =
            sym::trace_reading(&[SCHEDULE_CELL], || traced_schedule_values().named());
        let span = mass[0] - mass[n - 1];
        for m in [
            mass[0] + 500.0,
            mass[0],
            mass[3],
            0.5 * (mass[4] + mass[5]),
            mass[n - 1] - 500.0,
        ] {
            let i = interval((mass[0] - m) / span * (n - 1) as f64, n - 2);
            let want = rows.at(&rows.stage_index(st.stage), &mut Cursor::new(), m);
            for ((name, s), w) in fields.iter().zip(want.named()) {
                let got = sym::evaluate(&nodes, *s, &|input| match input {
                    "m" => m,
                    "n_f" => n as f64,
                    "m_first" => mass[0],
                    "m_span" => span,
                    "off_f" => 0.0,
                    part => cells[i][number(part, "sched_cell")],
                });
                assert_eq!(got.to_bits(), w.1.to_bits(), "{name} at m = {m}");
            }
        }
    }

    #[test]
    fn a_table_lookup_with_no_reader_or_a_branch_on_a_mask_is_refused() {
        let gather = std::panic::catch_unwind(|| {
            sym::trace(|| Sym::input("x").gather(|x| [x]));
        });
        assert!(gather.is_err());
        let branch = std::panic::catch_unwind(|| {
            sym::trace(|| crate::num::Mask::any(Sym::input("x").gt(Sym::splat(1.0))));
        });
        assert!(branch.is_err());
    }
}
