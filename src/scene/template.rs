//! [`TEMPLATE`]: the commented default scene. Every value it shows as a default is checked
//! against the one home of that default by `tests/scene_defaults.rs`.

/// The commented default scene printed by `saltation scene --template`: the paper's run C-3
/// (Table 1) for one grain, with every option and its default.
pub const TEMPLATE: &str = r#"# saltation scene. Units SI. Every key is optional unless marked; the values shown are the
# defaults (or, where marked "C-3", the paper's Table 1 run C-3).

seed = 1              # seed of every random stream (per grain)
duration = 10.0       # s of simulated time per grain, from its release

[fluid]
density = 1000.0              # kg/m^3
kinematic_viscosity = 1.0e-6  # m^2/s
gravity = 9.81                # m/s^2

[flow]
shear_velocity = 0.0429   # m/s (C-3). Required unless flume_width (+ depth, slope) is given:
# flume_width = 0.30      # m; then u* = sqrt(g R_h S0), R_h = B H/(B + 2H)
depth = 0.05              # m (C-3): free surface; velocity capped there, grains reflected
# surface = "reflecting"  # reflecting | absent (a deep flow: log law above depth, no reflection)
slope = 0.005             # bed slope S0 (C-3); default 0
kappa = 0.41
roughness = "rough"       # rough (z0 = ks/30) | van_rijn | fitted (needs mean_velocity) | given (needs z0)
# roughness_height = 0.006  # ks (m), default the bed grain diameter
# mean_velocity = 0.603     # m/s, only with roughness = "fitted" (C-3: 60.3 cm/s)
# z0 = 0.0002               # m, only with roughness = "given"
critical_shear_velocity = 0.0168  # m/s (C-3); default from van Rijn's Shields curve

[grains]
diameter = 0.006          # m (C-3)
density = 1080.0          # kg/m^3 (C-3: s = 1.08)
count = 1                 # grains that do not see each other (collision model "none")

[grains.release]
schedule = "uniform"      # uniform | paper (batches of `heights`, default 3 grains every 0.1 s,
                          # 30 grains) | list (one [[grains.release.grain]] per grain: t, x, height,
                          # u, w, and optionally its own diameter and density; or the same
                          # columns in a CSV file: file = "grains.csv", relative to this file)
x = 0.0                   # m
height = 0.5              # bottom height above the crests, in D (paper: heights = [0.5, 2.0, 3.5])
# u = 0.3                 # m/s; default the flow velocity at the grain centre
w = 0.0                   # m/s
interval = 0.0            # s between the releases of successive grains (paper: between batches, 0.1)
# jitter = 0.1            # paper only: seeded x jitter, +- jitter x D

[bed]
model = "stochastic"      # stochastic | geometric
# diameter = 0.006        # m, default the grain diameter
# crest_level = 0.0012    # m, default 0.2 x bed grain diameter
restitution = 0.65        # e (Moreno-Casas et al. 2020)
friction = 0.1            # f (Moreno-Casas et al. 2020)
stokes_damping = false    # e_wet = e exp(-35/St) (Legendre et al. 2006)
stop_apex_fraction = 0.01 # a rebound whose apex is below this x D has stopped
max_repeated_impacts = 10  # contacts per impact, the first included (stochastic: draws; geometric: bed grains touched at once)
on_stop = "relaunch"      # relaunch with (u, w) = (2u*, 2u*) (van Rijn 1984) | rest

[collision]
model = "none"            # grain-grain collisions: none | paper (Eqs. 11-14, random angle) | geometric
# beta = "lognormal"      # lognormal (Eq. 10) | constant (needs beta_constant)
# beta_mu_ln = -0.354     # Eq. 10
# beta_sigma_ln = 1.761   # Eq. 10
# beta_max = 1.0          # cap beta (beta > 1 adds kinetic energy); default none (= inf)
# window_max = 5e-3       # s, longest synchronisation window for locating contacts
# angle = "sin2_cdf"      # Eq. 9 reading: sin2_cdf | sin2_density | uniform (paper model only)
# contact = "located"     # located (in time) | fixed_step (overlap tested every check_interval)
# check_interval = 1e-3   # s, fixed_step only
# max_collisions = 10000000  # a run stops (with an error) past this many contacts (collisions and touches)
# exclusion = "until_separated"  # until_separated | none (fixed_step only)

[forces]
drag = "clift_gauvin"     # clift_gauvin | schiller_naumann | constant (needs drag_coefficient)
lift = "wiberg_smith"     # wiberg_smith | saffman | none
lift_coefficient = 0.2    # C_L, only with wiberg_smith
# saffman_alpha = 20.0    # only with saffman
added_mass_coefficient = 0.5  # C_m; 0 switches added mass off

[integrator]
method = "dopri5"         # dopri5 | dop853 (8th order) | rodas (stiff: tiny grains) | auto (dopri5, switching to rodas when stiff) | rk4 | verlet
rtol = 1e-6               # adaptive methods (dopri5, dop853, rodas, auto) only
# atol = 1e-9             # adaptive methods only; default rtol x 1e-3
# dt = 1e-4               # s, rk4 and verlet only
# implicit = "fixed_point" # verlet only: fixed_point | newton (stable for stiff, tiny grains)

[output]
trajectories = false      # write trajectories.csv
# dt_out = 1e-3           # s, sampling of the trajectories (only with trajectories = true)
"#;
