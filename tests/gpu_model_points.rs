//! GPU smoke test: the WGSL model (shaders/model.wgsl, constants from the generated prelude)
//! against the Rust model at a few thousand flight conditions, to f32 precision.
//! Skips without an adapter, except with ASCENTMC_REQUIRE_GPU=1 (CI), where it fails.

mod common;

use ascentmc::gpu::model_points::{evaluate, ModelPoint, VehicleParamsGpu, OUTPUTS};
use ascentmc::model::{Stage, Vehicle};
use common::paper::RE;

#[test]
fn vehicle_params_layout_is_eight_f32_and_the_stage_rows() {
    // WGSL struct VehicleParams: eight f32 scales, then the three stage slots' data (13 fields
    // each) as ten vec4 rows: size 32 + 160, align 4 (a multiple of 16, as a uniform wants).
    assert_eq!(std::mem::size_of::<VehicleParamsGpu>(), 192);
    assert_eq!(std::mem::align_of::<VehicleParamsGpu>(), 4);
}

#[test]
fn wgsl_model_matches_rust_model_to_f32_precision() {
    let Some(ctx) = common::gpu_context() else {
        return;
    };
    // A grid from sea level to 170 km, Mach 0.1 to ~25, alpha -6..+10 deg, both stages,
    // with the transonic C_M2 peak sampled densely.
    let mut points = Vec::new();
    for ih in 0..24 {
        let h_km = ih as f32 * 7.4;
        for iv in 0..22 {
            let v = if iv < 10 {
                100.0 + iv as f32 * 45.0
            } else {
                550.0 + (iv - 10) as f32 * 600.0
            };
            for ia in 0..5 {
                let alpha = (-6.0 + ia as f32 * 4.0).to_radians();
                let stage = if (ih + iv + ia) % 2 == 0 {
                    Stage::FIRST
                } else {
                    Stage::at(1)
                };
                points.push(ModelPoint {
                    h_km,
                    v,
                    alpha,
                    stage,
                });
            }
        }
    }
    // The paper's vehicle and one whose stage data differ in every number the buffers carry.
    for def in [ascentmc::model::VehicleDef::als(), common::other_vehicle()] {
        compare_on(&ctx, def, &points);
    }
}

fn compare_on(
    ctx: &ascentmc::gpu::GpuContext,
    def: &'static ascentmc::model::VehicleDef,
    points: &[ModelPoint],
) {
    let veh = Vehicle {
        cl_scale: 1.1,
        cd_scale: 0.9,
        cm_scale: 1.05,
        density_scale: 0.97,
        thrust_scale: 1.01,
        ..Vehicle::of(def)
    };
    let gpu = evaluate(ctx, &veh, points).expect("GPU evaluation");
    let mut worst = [0.0f64; 12];
    for (p, g) in points.iter().zip(&gpu) {
        let f = veh.forces(
            p.stage,
            RE + p.h_km as f64 * 1000.0,
            p.v as f64,
            p.alpha as f64,
        );
        // "Not tiny": a floor below which an absolute error of 1e-5 of the floor is accepted.
        // Coefficients that cross zero get a floor of 0.01; the aerodynamic forces and moment
        // the same floor on their coefficient (0.01 qbar S, 0.01 qbar S cbar).
        let st = def.stage(p.stage.index());
        let (qs, cbar) = (f.qbar * st.s_ref, st.cbar);
        let floors = [
            1e-3,
            1.0,
            1e-12,
            1e-6,
            1e-6,
            1e-2,
            1e-2,
            1e-2,
            1.0,
            1e-2 * qs,
            1e-2 * qs,
            1e-2 * qs * cbar,
        ];
        let cpu = [
            f.mach,
            f.sound_speed,
            f.density,
            f.pressure,
            f.qbar,
            f.cl,
            f.cd,
            f.cm,
            f.thrust,
            f.lift,
            f.drag,
            f.moment,
        ];
        for k in 0..12 {
            let scale = cpu[k].abs().max(floors[k]);
            let e = (g[k] as f64 - cpu[k]).abs() / scale;
            worst[k] = worst[k].max(e);
            assert!(
                e <= 1e-5,
                "{} at h={} km V={} alpha={} rad {:?}: gpu {} cpu {} (rel {e:.2e})",
                OUTPUTS[k],
                p.h_km,
                p.v,
                p.alpha,
                p.stage,
                g[k],
                cpu[k]
            );
        }
    }
    println!(
        "{} points on the GPU, vehicle {}; worst relative error per output:",
        points.len(),
        def.name
    );
    for k in 0..12 {
        println!("  {:>15}: {:.2e}", OUTPUTS[k], worst[k]);
    }
}
