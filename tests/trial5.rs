//! Trial 5 (17 Dec): a new user's trial of the geometric bed after its crest-dip check and the
//! 1e-9 D separation after a rebound, of the adaptive controller's reformulation, and of the
//! command line (determinism, bad input, interrupted runs).

mod common;

use common::bed::deepest_inside;
use saltation::scene::Scene;
use saltation::sim::simulate_scene;

/// A grain sliding up a bed grain's upstream flank enters it unseen. One 0.47 mm grain
/// (s = 1.08) on bed grains 1.25 D across, restitution 0.9 damped to nearly 0 by the Stokes
/// number, friction 0.5, Dopri5 at the default rtol 1e-6 (found by a random 60-grain scene,
/// seed 1062 of the trial's generator). It lands at 0.08303 s on the upstream flank of bed
/// grain 9 (x = 5.116 mm, 0.2 mm before its crest) and rebounds along the flank: (u, w) =
/// (0.0295, 0.0126) m/s, a normal velocity of only +7e-6 m/s. The stop rule sees no stop (the
/// centripetal need of the tangential speed exceeds the normal part of gravity, so it expects
/// the grain to leave), but drag and lift press it onto the flank: from 0.08309 s to 0.0854 s
/// every sample is inside bed grain 9, 2.9e-4 D deep at 0.0845 s (0.14 um), and it leaves
/// again with no impact located. Over 0.2 s it does this four times (2.2e-4 to 3.0e-4 D each),
/// and in the 60-grain scene every grain does. Rodas at 1e-6, Dopri5 at 1e-10, RK4 and Verlet
/// at dt = 1e-5 keep it outside (smallest gap ≥ 0); DOP853 at 1e-8 enters too (2.9e-4 D). Likely
/// the grace interval after the rebound (100 × the time tolerance): the 1e-9 D clearance is
/// used up inside it, so the bed guard's starting sign is already negative and its entry
/// crosses no zero. Reproduce: `saltation run` of this scene with `dt_out = 1e-5`, gap from the
/// trajectory as below. Not one method's: a random 100-grain scene under Rodas at rtol 1e-3
/// (seed 5157: 0.78 mm grains on bed grains 2 D across, restitution 1 damped by the Stokes
/// number, friction 2) has every grain do the same after its first bed-to-bed hop (5.5e-4 D
/// deep for 3 ms), and the DOP853 case below goes 1.1e-3 D deep.
///
/// Fixed the same day, twice over. The cause was not the grace interval: the rebound's step
/// was one Dopri5 step of 2.4 ms, clear of the bed at both ends, in which the distance to bed
/// grain 9's centre first grew (the +7e-6 m/s), then fell and rose again, so the dip check
/// (which looked for an approach at the step's start and a recession at its end) saw none.
/// `BedGeometry::hidden_dip` now reads the path at 8 sub-intervals of the step (a sample
/// inside is a dip; an approach then recession between two samples is checked at its closest
/// approach). With that alone the grain slid up the flank in 340 micro-hops (1.7 us apart, 337
/// counted) in 0.09 s. And the stop rule's pressing force was gravity's alone: it now takes
/// every force of the grain's equations at the contact (the drag pushes the grain onto an
/// upstream flank), so this rebound is a stop (the grain rests on the flank: 4 hops, 1
/// counted, as before, but outside the bed grain).
const FLANK_SCENE: &str = r#"seed = 1062
duration = 0.09
[flow]
shear_velocity = 0.009509524169274215
slope = 0.02
depth = 0.009444117146378316
[grains]
diameter = 0.0004722058573189158
density = 1080.0
[bed]
model = "geometric"
diameter = 0.0005916162180710996
crest_level = 0.0
restitution = 0.9
friction = 0.5
stokes_damping = true
on_stop = "rest"
[integrator]
method = "dopri5"
rtol = 1e-06
[output]
trajectories = true
dt_out = 0.00001
"#;

const FLANK_D: f64 = 0.0004722058573189158;
const FLANK_DB: f64 = 0.0005916162180710996;

#[test]
fn a_grain_sliding_up_a_flank_never_enters_the_bed_grain() {
    let inside = deepest_inside(FLANK_SCENE, FLANK_D, FLANK_DB, 0.0, 1e-5);
    assert!(
        inside.is_empty(),
        "(grain, t, deepest gap/D) inside a bed grain: {inside:?}"
    );
}

/// The same scene under Rodas keeps the grain outside every bed grain (to 1e-9 D): the
/// geometry of the check above is right, and the flank scene is one that can be done.
#[test]
fn the_flank_scene_under_rodas_stays_outside_the_bed() {
    let src = FLANK_SCENE.replace("method = \"dopri5\"", "method = \"rodas\"");
    let inside = deepest_inside(&src, FLANK_D, FLANK_DB, 0.0, 1e-9);
    assert!(
        inside.is_empty(),
        "(grain, t, deepest gap/D) inside a bed grain: {inside:?}"
    );
}

/// A grain settled in a valley between two bed grains chatters for ever when
/// `stop_apex_fraction = 0` (a value the scene accepts, [0, 10]). One 0.27 mm grain (s = 1.5)
/// on bed grains 2.2 D across, restitution 0.3, friction 10 (found by a random 10-grain scene
/// whose 0.5 s took 251 s and wrote a 3.3 GB hops.csv of 10.3 million hops): it lands in the
/// valley near x = 1.638 mm at 0.0217 s, its bounces shrink geometrically to 0.47 us by
/// 0.02174 s and then stay there: a "hop" every 0.465 us to the end (60 776 hops in 0.05 s,
/// 60 773 counted, SH = -0.0736 D, each impact with w = +7.2e-8 m/s, zero stops). Every
/// method gives the same (Dopri5, DOP853, Rk4: 60 776; Rodas 60 783, Verlet 60 880), so it is
/// the rebound, not the integrator. docs/model.md §3 says "a sequence that does not end is
/// chattering, which the Zeno guard catches", but the guard (more than 10 events within 1 us)
/// never fires at one event per 0.465 us; with `stop_apex_fraction = 1e-6` the grain stops
/// after 9 hops. Either the value 0 should be refused or the valley's chatter caught: it is
/// refused now (below).
const VALLEY_SCENE: &str = r#"seed = 14
duration = 0.05
[flow]
shear_velocity = 0.012195349974157063
depth = 0.013401834471354297
[grains]
diameter = 0.00026803668942708593
density = 1500.0
[grains.release]
x = 0.0003877424440742725
[bed]
model = "geometric"
diameter = 0.00058887149112797
crest_level = 0.0
restitution = 0.3
friction = 10.0
stop_apex_fraction = 0.0
[integrator]
method = "dopri5"
"#;

/// Fixed (17 Dec) by refusing the value: `bed.stop_apex_fraction` is now in (0, 10], and the
/// scene gets a message naming the field, its value and the range.
#[test]
fn a_stop_apex_fraction_of_zero_is_refused() {
    let err = Scene::from_toml(VALLEY_SCENE).unwrap_err().to_string();
    assert!(
        err.contains("bed.stop_apex_fraction") && err.contains("(0, 10]"),
        "{err}"
    );
}

/// The same grain with a small but positive apex threshold stops in the valley within a few
/// hops (9 with every method).
#[test]
fn a_grain_in_a_valley_stops_with_a_tiny_apex_threshold() {
    let src = VALLEY_SCENE.replace("stop_apex_fraction = 0.0", "stop_apex_fraction = 1e-6");
    let scene = Scene::from_toml(&src).unwrap();
    let out = simulate_scene(&scene).unwrap();
    let c = out.run.counters();
    assert!(
        c.stops >= 1 && c.hops < 50,
        "hops {}, stops {}",
        c.hops,
        c.stops
    );
}

/// The same entry, deeper, under DOP853 at rtol 1e-3: one 0.60 mm grain (s = 1.08) on bed
/// grains 2.95 D across, restitution 0.1 damped by the Stokes number, friction 0.5 (found by a
/// random 10-grain scene, seed 212 of the trial's sliding generator; every grain did it). The
/// grain lands at 0.04079 s on the upstream flank of bed grain 3 (x = 4.772 mm, its centre at
/// 5.282 mm) and rebounds along it, (u, w) = (0.0364, 0.0175) m/s; from 0.0411 s to 0.0471 s
/// every sample is inside bed grain 3, 1.1e-3 D deep (0.66 um) at 0.04525 s, and it comes out
/// with no impact located. DOP853 at rtol 1e-6, Dopri5 and Rodas at 1e-3 and 1e-6, auto, RK4
/// at dt = 1e-4 and Verlet at 1e-5 keep it outside (smallest gap ≥ 6e-13 D). Fixed with the
/// flank case above.
const FLANK_DOP853_SCENE: &str = r#"seed = 212
duration = 0.06
[flow]
shear_velocity = 0.019318719766271454
slope = 0.0
depth = 0.029818479118185425
[grains]
diameter = 0.0005963695823637085
density = 1080.0
[grains.release]
x = 0.0005176622974314811
[bed]
model = "geometric"
diameter = 0.0017607248886188582
crest_level = 0.0
restitution = 0.1
friction = 0.5
stokes_damping = true
on_stop = "rest"
[integrator]
method = "dop853"
rtol = 0.001
[output]
trajectories = true
dt_out = 0.0001
"#;

#[test]
fn a_grain_sliding_up_a_flank_never_enters_the_bed_grain_under_dop853() {
    let inside = deepest_inside(
        FLANK_DOP853_SCENE,
        0.0005963695823637085,
        0.0017607248886188582,
        0.0,
        1e-5,
    );
    assert!(
        inside.is_empty(),
        "(grain, t, deepest gap/D) inside a bed grain: {inside:?}"
    );
}
