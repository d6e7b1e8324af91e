//! Trial 4 (17 Dec): a new user's trial of the many-grain world after the rollback replay.
//! The three problems below were fixed the same day (the geometric bed's rebound in
//! `GrainSystem::rebound`: a rebound heading down too weakly to leave the bed grain is a stop,
//! and one into a bed grain the grain already touches follows at once; a grain–grain collision
//! while awaiting take-off starts a hop, `GrainSystem::note_pair_collision`).
//!
//! Every hop row counts its grain–grain collisions (`pair_collisions`), and the README says
//! that twice the collision count can exceed the sum over the rows only by the collisions of
//! each grain's last hop, still in flight at the end. On the geometric bed a rebound that
//! still points down (into the next bed grain) closes the hop but opens none until the grain
//! takes off (`GrainSystem::awaiting_takeoff`). A grain–grain collision in that interval is
//! counted into the hop already closed (`note_pair_collision` adds to `self.hop`, which
//! `open_hop` then overwrites), so it is in no row of `hops.csv`; so is a surface hit there,
//! and the heights reached (SH) in it. In the scene below (12 grains of 36 mm on bed grains
//! twice their size, found by a random scene) grain 11 hits the bed at 8.1837 s, descends
//! into the valley between two bed grains for 0.15 s, is hit by grain 8 at 8.2169 s, and
//! takes off at 8.3304 s: the collision is in `collisions.csv` but in no hop.

mod common;

use common::bed::deepest_inside;
use saltation::scene::Scene;
use saltation::sim::simulate_scene;

const GAP_SCENE: &str = r#"seed = 14760
duration = 9.489504354680847
[flow]
shear_velocity = 0.04199716972509755
depth = 0.36706870340542597
slope = 0.02
[grains]
diameter = 0.03632942638650097
density = 1080.0
count = 12
[grains.release]
schedule = "uniform"
interval = 0.23269331939669702
height = 4.906372081861205
[bed]
model = "geometric"
diameter = 0.07265885277300194
crest_level = 0.0
restitution = 1.0
friction = 0.1
[collision]
model = "paper"
beta_max = 0.5
[integrator]
method = "rodas"
rtol = 1e-06
"#;

/// For each grain: (collisions it takes part in, sum of its hops' `pair_collisions`,
/// collisions after its last hop's impact, i.e. in its last hop still in flight).
fn collision_books(src: &str) -> Vec<(usize, usize, u64, usize)> {
    let scene = Scene::from_toml(src).unwrap();
    let out = simulate_scene(&scene).unwrap();
    let mut books = Vec::new();
    for (g, run) in out.run.grains.iter().enumerate() {
        let mine: Vec<f64> = out
            .collisions
            .iter()
            .filter(|c| c.a == g || c.b == g)
            .map(|c| c.t)
            .collect();
        let rows: u64 = run.hops.iter().map(|h| h.pair_collisions as u64).sum();
        let last = run.hops.last().map_or(f64::NEG_INFINITY, |h| h.t_impact);
        let after = mine.iter().filter(|&&t| t > last).count();
        books.push((g, mine.len(), rows, after));
    }
    books
}

#[test]
fn every_collision_of_a_grain_is_in_one_of_its_hops_or_its_last_flight() {
    let bad: Vec<_> = collision_books(GAP_SCENE)
        .into_iter()
        .filter(|&(_, n, rows, after)| rows + after as u64 != n as u64)
        .collect();
    assert!(
        bad.is_empty(),
        "(grain, collisions, sum of pair_collisions over its hops, collisions after its last impact): {bad:?}"
    );
}

#[test]
fn the_gap_scene_is_valid_and_collides() {
    let books = collision_books(GAP_SCENE);
    assert_eq!(books.len(), 12);
    assert!(books.iter().map(|b| b.1).sum::<usize>() > 0);
}

/// A single grain (no collisions) on the geometric bed with a low restitution and high
/// friction: after its first bed-to-bed hop it lands at 0.0367 s, takes six repeated impacts
/// (each rebound still heading into the next bed grain) and then sinks through the bed: at
/// 0.052 s its centre is 0.40 mm inside bed grain 2 (centre (4.92 mm, -1.23 mm)), at 0.067 s
/// below the bed grains' tops, and it falls on at its settling velocity to z = -0.90 m by 2 s,
/// with no further bed impact. The deepest a grain can sit is the valley between two bed
/// grains, where it touches both. Not a step passing over the bed grain: RK4 at dt = 1e-5 s,
/// DOP853 at rtol 1e-8 and Rodas sink the same way (Dopri5 at rtol 1e-10 happens to stop the
/// grain first). Likely cause: the bed guard is the smallest gap over the nearest bed grains;
/// a repeated impact in the valley rebounds the grain off one bed grain while it already
/// touches or overlaps the other, so the guard is at or below zero at the restart, its sign
/// after the grace interval is taken as the starting sign, and it never crosses again.
const SINK_SCENE: &str = r#"duration = 2.0
[flow]
shear_velocity = 0.0166
depth = 0.08
[grains]
diameter = 0.0042
density = 2650.0
[bed]
model = "geometric"
diameter = 0.00246
crest_level = 0.0
restitution = 0.1
friction = 0.5
on_stop = "rest"
[output]
trajectories = true
dt_out = 0.001
"#;

#[test]
fn a_grain_never_sinks_through_the_geometric_bed() {
    let scene = Scene::from_toml(SINK_SCENE).unwrap();
    let out = simulate_scene(&scene).unwrap();
    let (d, db) = (0.0042_f64, 0.00246_f64);
    // Bed grains centred at (k·Db, crest − Db/2) = (k·Db, −Db/2); the lowest centre that
    // touches two neighbours is at the valley.
    let valley = -db / 2.0 + (((d + db) / 2.0).powi(2) - (db / 2.0).powi(2)).sqrt();
    let below: Vec<(f64, f64)> = out.run.grains[0]
        .trajectory
        .iter()
        .filter(|s| s.z < valley - 1e-6)
        .map(|s| (s.t, s.z))
        .take(5)
        .collect();
    assert!(
        below.is_empty(),
        "centre below the deepest valley z = {valley:.6} m: (t, z) {below:?}"
    );
}

/// The same gap with a whole flight in it. 50 mixed grains (found by a random scene): grain 15
/// lands at 0.87394 s on the geometric bed (restitution 0, friction 2: the rebound heads into the
/// next bed grain), is hit by another grain 3e-5 s later, flies up to 4.9 D above the crest
/// level and lands again at 0.94734 s; that flight is no hop: hop 19 ends at 0.87394 s and hop
/// 20 takes off at 0.94734 s, so its SH, SL and its collision are in no row of `hops.csv`
/// (grain 40 likewise, 4.7 D at 1.0894 s). Not only collisions: grain 13, sent down onto the
/// bed by a collision at 0.61988 s, lands at 0.61992 s with its rebound heading into the next
/// bed grain, and the flow (lift and drag near the bed) then raises it 1.2 D above the crests
/// with no contact at all before it lands and takes off at 0.64411 s. The flag
/// `GrainSystem::awaiting_takeoff` is kept until the next bed contact whatever happens in
/// between (a collision, the flow), so the whole flight joins the impact sequence.
/// (SH here is over the crest level plus the grain's own D/2, as in `hops.csv`.)
/// (t, x, height, (u, w), diameter, density) of each listed grain.
type Listed = (f64, f64, f64, Option<(f64, f64)>, f64, f64);
const FLIGHT_GRAINS: [Listed; 50] = [
    (
        0.03532006319947084,
        0.0032265546281158015,
        0.2316685995389829,
        None,
        0.0003105632483032127,
        2650.0,
    ),
    (
        0.08786583864166007,
        0.004708384732037002,
        0.8113419481855426,
        None,
        0.0004718542139562513,
        2650.0,
    ),
    (
        0.12125817555052679,
        0.006375035909312008,
        3.266011158554998,
        None,
        0.00037264155992324584,
        1893.7548095157733,
    ),
    (
        0.12125817555052679,
        0.009040596057045856,
        0.5640734039615309,
        Some((2.3664546480528017, -0.32799462814328195)),
        0.00029138075001484135,
        2838.948269301076,
    ),
    (
        0.16494104453043051,
        0.013418110738098878,
        2.0010470289331943,
        Some((-0.4166358469085967, -0.33718810051485)),
        0.000496324741068515,
        1919.5560873198951,
    ),
    (
        0.16494104453043051,
        0.016548962574341217,
        1.6778144790531009,
        None,
        0.0004348939972631928,
        1928.2766017531767,
    ),
    (
        0.16494104453043051,
        0.01912357755961625,
        1.4040329385460222,
        Some((1.904877051114286, 0.17206971492416231)),
        0.00020635981734081415,
        2650.0,
    ),
    (
        0.20813030594636656,
        0.021129721427227452,
        2.9990904482915974,
        None,
        0.0005129710989686713,
        3015.013275453193,
    ),
    (
        0.20813030594636656,
        0.024210884061832343,
        0.8238833677022539,
        Some((1.7819812422119874, 0.26581034555431127)),
        0.0006449204739576212,
        2650.0,
    ),
    (
        0.2586964357819395,
        0.026602911746637408,
        0.8585428939654651,
        None,
        0.0004071202107249883,
        3524.9500716608245,
    ),
    (
        0.2586964357819395,
        0.027673585145522435,
        2.9139458394471403,
        Some((3.297736406290511, 0.3143241748407279)),
        0.00021490861960751998,
        3910.707168548012,
    ),
    (
        0.2974997237205574,
        0.03187250530575942,
        2.0525110641141215,
        None,
        0.0005004174609983034,
        2650.0,
    ),
    (
        0.35838531692147985,
        0.03520347323411319,
        1.7480477969446548,
        None,
        0.0003143970636280006,
        2501.165515772762,
    ),
    (
        0.35838531692147985,
        0.03821221286932832,
        1.4729290490021145,
        Some((0.8695145739275402, -0.2497641990345838)),
        0.0002358769930894611,
        3811.3716492780595,
    ),
    (
        0.35838531692147985,
        0.041255308416597004,
        3.6498072237896046,
        None,
        0.0007683183689029279,
        3587.352126857924,
    ),
    (
        0.4021229759688961,
        0.04410836021045503,
        2.761699181139164,
        None,
        0.00019530006438064738,
        3638.9562888518603,
    ),
    (
        0.4021229759688961,
        0.04729753748447109,
        2.4494596806764624,
        None,
        0.0004849081164025025,
        2650.0,
    ),
    (
        0.4021229759688961,
        0.04792114073693524,
        1.760561503725104,
        None,
        0.00045466545158096727,
        2650.0,
    ),
    (
        0.4021229759688961,
        0.04908250718061904,
        1.8321563773955076,
        None,
        0.0005057133897869261,
        2650.0,
    ),
    (
        0.4021229759688961,
        0.051893433327701105,
        3.77858597942917,
        None,
        0.0002644494548058097,
        2650.0,
    ),
    (
        0.45149273906618076,
        0.054804351478881776,
        3.8404874461214016,
        Some((-1.0382968157545376, -0.16599496398109576)),
        0.00044560723098452355,
        3221.9304061215007,
    ),
    (
        0.45149273906618076,
        0.05800553850887055,
        1.0302546857089512,
        None,
        0.0007828239571483634,
        2650.0,
    ),
    (
        0.45149273906618076,
        0.05958877305214763,
        1.1217879425651116,
        None,
        0.0003988274406027679,
        3035.4954918399994,
    ),
    (
        0.45149273906618076,
        0.061087786265522484,
        2.4978678371691467,
        None,
        0.0004584144123293911,
        2093.1327604987937,
    ),
    (
        0.45149273906618076,
        0.06404148413957117,
        0.4440775775020822,
        Some((0.9429213293525471, -0.07179667193415147)),
        0.00020760800709345684,
        1994.6101746610902,
    ),
    (
        0.45149273906618076,
        0.06590915982194082,
        0.2608836557747689,
        None,
        0.0005012793165529339,
        2650.0,
    ),
    (
        0.48433764928125145,
        0.06766076476848801,
        0.7484429558738239,
        None,
        0.00031083821476928495,
        2650.0,
    ),
    (
        0.48433764928125145,
        0.0704224806739467,
        3.7526293328081426,
        Some((1.7485700682450003, -0.20127546988309603)),
        0.0006366236651490758,
        2650.0,
    ),
    (
        0.48433764928125145,
        0.07363793874142405,
        1.0143023910918276,
        Some((1.023686529558148, -0.11799119035054773)),
        0.00025441742446673016,
        2040.7369408464979,
    ),
    (
        0.5239842076921113,
        0.07653643359533183,
        1.1745716958527783,
        Some((-0.20665490727622604, -0.11659746973330132)),
        0.00039520631304479717,
        2176.4881913248287,
    ),
    (
        0.5755188667201433,
        0.07707951328304158,
        1.9622174225288944,
        None,
        0.0004869224132472495,
        2543.276196728044,
    ),
    (
        0.6181056990339471,
        0.07972100208706459,
        2.2319190436315357,
        None,
        0.0002479410823747946,
        2650.0,
    ),
    (
        0.6803705154511783,
        0.08048813633390063,
        3.289853621107209,
        Some((0.5236300479184544, 0.09583446257226652)),
        0.00045044971141829863,
        2650.0,
    ),
    (
        0.6803705154511783,
        0.08317587907469794,
        3.576012118256007,
        None,
        0.0002808915478319929,
        2650.0,
    ),
    (
        0.6803705154511783,
        0.08599046637790161,
        3.9364159644298238,
        Some((1.2221850413202446, 0.2999327530858361)),
        0.00022503605131631078,
        2650.0,
    ),
    (
        0.6803705154511783,
        0.08807285732126792,
        3.4331682581574468,
        Some((-0.149623939407694, -0.17737831215152053)),
        0.0002195897309518,
        2650.0,
    ),
    (
        0.6803705154511783,
        0.09078064164272012,
        2.3645460123001025,
        Some((3.0600827636744516, 0.10054976498018578)),
        0.00045630614474259835,
        2650.0,
    ),
    (
        0.6803705154511783,
        0.09383664614751326,
        3.338586725397214,
        None,
        0.00024240635076172175,
        3649.0245113710434,
    ),
    (
        0.6803705154511783,
        0.09734770738705231,
        0.2416765417819282,
        None,
        0.00044696152971678547,
        2586.5276806116262,
    ),
    (
        0.6803705154511783,
        0.0984055192726247,
        3.292649939207659,
        Some((-1.005394899549115, -0.18818874956936216)),
        0.0004445066091003447,
        1855.4887823182014,
    ),
    (
        0.6803705154511783,
        0.10075282238379404,
        1.1925208327548362,
        None,
        0.00024577798584599016,
        2650.0,
    ),
    (
        0.6803705154511783,
        0.1033832149399736,
        0.23095983051306135,
        None,
        0.0004602703579942033,
        2077.9443575241557,
    ),
    (
        0.7179920392302717,
        0.10632279015179759,
        1.1754136273281093,
        None,
        0.0005718692939230471,
        2650.0,
    ),
    (
        0.7179920392302717,
        0.10695919206647975,
        3.166103663239269,
        None,
        0.00021750199011475087,
        2285.300176841621,
    ),
    (
        0.7179920392302717,
        0.10853064196599285,
        2.792930694333334,
        None,
        0.00022647802627409234,
        2650.0,
    ),
    (
        0.7582162210029065,
        0.11097364441382725,
        1.2028202725537933,
        None,
        0.0002827338567697518,
        2650.0,
    ),
    (
        0.7582162210029065,
        0.11143322769468848,
        1.023023810784387,
        Some((2.5799204411570207, -0.15038507098872556)),
        0.00019537614227805997,
        2650.0,
    ),
    (
        0.7582162210029065,
        0.1152251417576664,
        1.9209598440646758,
        Some((0.8478436144477329, -0.24127135484199205)),
        0.00042721432000138713,
        2537.4098950996135,
    ),
    (
        0.7582162210029065,
        0.11774935617905334,
        1.969789438974877,
        None,
        0.0005088568658975814,
        2650.0,
    ),
    (
        0.7582162210029065,
        0.1223280160416206,
        1.2597108499146876,
        None,
        0.0006588977234291671,
        2650.0,
    ),
];

fn flight_scene() -> String {
    let mut s = String::from(
        r#"seed = 864965
duration = 0.6617005829556346
[flow]
shear_velocity = 0.11347905147400425
depth = 0.006843630922043331
surface = "absent"
slope = 0.005
[grains]
diameter = 0.0003900620962205629
density = 2650.0
count = 50
[grains.release]
schedule = "list"
"#,
    );
    for &(t, x, h, uw, d, rho) in FLIGHT_GRAINS.iter() {
        s.push_str(&format!(
            "[[grains.release.grain]]\nt = {t:?}\nx = {x:?}\nheight = {h:?}\n"
        ));
        if let Some((u, w)) = uw {
            s.push_str(&format!("u = {u:?}\nw = {w:?}\n"));
        }
        s.push_str(&format!("diameter = {d:?}\ndensity = {rho:?}\n"));
    }
    s.push_str(
        r#"[bed]
model = "geometric"
diameter = 0.00019503104811028146
crest_level = 0.00019503104811028146
restitution = 0.0
friction = 2.0
[collision]
model = "paper"
beta = "constant"
beta_constant = 0.9
contact = "fixed_step"
check_interval = 3.152843223660305e-05
[integrator]
method = "rodas"
rtol = 1e-08
[output]
trajectories = true
dt_out = 0.0001323401165911269
"#,
    );
    s
}

#[test]
fn no_flight_hides_between_an_impact_and_the_next_take_off() {
    let scene = Scene::from_toml(&flight_scene()).unwrap();
    let out = simulate_scene(&scene).unwrap();
    let crest = 0.00019503104811028146;
    let mut hidden = Vec::new();
    for (g, run) in out.run.grains.iter().enumerate() {
        let d = run.diameter;
        for p in run.hops.windows(2) {
            let (a, b) = (p[0].t_impact, p[1].t_takeoff);
            let top = run
                .trajectory
                .iter()
                .filter(|s| s.t > a && s.t < b)
                .map(|s| (s.z - crest - d / 2.0) / d)
                .fold(f64::NEG_INFINITY, f64::max);
            // A rebound heading into the next bed grain stays below the crests; a flight
            // that clears them by half a diameter is a hop.
            if top > 0.5 {
                hidden.push((g, p[0].hop, a, b, top));
            }
        }
    }
    assert!(
        hidden.is_empty(),
        "(grain, hop, its impact, next take-off, highest bottom in between in D above the crests): {hidden:?}"
    );
}

#[test]
fn the_flight_scene_is_valid_and_runs() {
    let scene = Scene::from_toml(&flight_scene()).unwrap();
    assert_eq!(scene.count, 50);
    let out = simulate_scene(&scene).unwrap();
    assert!(!out.collisions.is_empty());
}

/// Found while fixing the above (17 Dec), fixed the same day: a grain passing fast over a
/// geometric bed of grains larger than itself (3.7 m/s over bed grains 2 D across, DOP853 at
/// rtol 1e-5) crossed a bed grain's crest inside one step: the bed guard was positive at both
/// ends of the step and the dip between them (−0.027 D at the sampled 0.030 s, grain 0 over bed
/// grain 7) was not seen, so no impact was located and the trajectory passed through the bed
/// grain's top. Every one of these 5 grains did it 0.03 s after its release. Now the grain's
/// system reports such a dip (`System::hidden_crossing`, `BedGeometry::hidden_dip`: the
/// closest approach to each bed grain the step passes) and the driver locates the impact.
const FAST_SCENE: &str = r#"duration = 1.0
[flow]
shear_velocity = 0.4409403192708899
slope = 0.02
[grains]
diameter = 0.007864089639129438
density = 22000.0
count = 5
[grains.release]
schedule = "uniform"
interval = 0.2
[bed]
model = "geometric"
diameter = 0.015728179278258876
crest_level = 0.007864089639129438
restitution = 0.0
friction = 2.0
[integrator]
method = "dop853"
rtol = 1e-05
[output]
trajectories = true
dt_out = 0.002
"#;

#[test]
fn a_fast_grain_never_passes_through_a_bed_grain() {
    let inside = deepest_inside(
        FAST_SCENE,
        0.007864089639129438,
        0.015728179278258876,
        0.007864089639129438,
        1e-3,
    );
    assert!(
        inside.is_empty(),
        "(grain, t, gap/D) inside the bed: {inside:?}"
    );
}

/// Found by a rerun of trial 4's random scenes after the fix above (17 Dec, fixed the same
/// day): a 0.3 mm grain at 1.25 m/s over bed grains half its size (Rodas at rtol 1e-3,
/// restitution 0.9 damped by the collision Stokes number) grazed a crest that the new check
/// found; the rebound left the bed grain tangentially (normal velocity damped to zero), so the
/// grain began its next step a rounding error inside it (gap −8e-14 D), the bed guard's sign
/// there was negative, and its entry into the next bed grain crossed no zero: it fell through
/// the bed (0.015 D inside at 0.4007 s, then below the bed grains). A rebound now places the
/// grain 1e-9 D clear of the bed grains it touches (`BedGeometry::separate`). In the random
/// scene (100 grains) 42 grains went through with the check alone, 10 before it, none now.
const GRAZE_SCENE: &str = r#"seed = 270026
duration = 0.8453041644977819
[flow]
shear_velocity = 0.11343322975832468
depth = 0.002147092591192833
slope = 0.0
[grains]
diameter = 0.0003028131040994016
density = 2650.0
count = 1
[grains.release]
schedule = "list"
[[grains.release.grain]]
t = 0.08383091714976287
x = 0.01891656531311338
height = 3.515311343861165
[bed]
model = "geometric"
diameter = 0.0001514065520497008
crest_level = 7.57032760248504e-05
restitution = 0.9
friction = 0.0
stokes_damping = true
on_stop = "rest"
[integrator]
method = "rodas"
rtol = 0.001
[output]
trajectories = true
dt_out = 0.00016906083289955638
"#;

#[test]
fn a_tangential_rebound_never_lets_a_grain_through_the_next_bed_grain() {
    let inside = deepest_inside(
        GRAZE_SCENE,
        0.0003028131040994016,
        0.0001514065520497008,
        7.57032760248504e-05,
        1e-3,
    );
    assert!(
        inside.is_empty(),
        "(grain, t, gap/D) inside the bed: {inside:?}"
    );
}
