//! [`SceneFile::validate`]: one validator per section, called in a fixed order (the first
//! error found is the one reported), then the cross checks of the releases, the derived
//! numbers and the work. Every default is read from its one home (see the module doc of
//! [`super`]); every range from [`limits`].

use super::error::{
    clip, finite, in_range, invalid, num, range, speed, Quoted, SceneError, MAX_ECHO_CHARS,
};
use super::file::{
    BedSection, CollisionSection, FlowSection, FluidSection, ForcesSection, GrainsSection,
    IntegratorSection, OutputSection, ReleaseEntry, SceneFile,
};
use super::{
    limits, CollisionConfig, IntegratorChoice, Release, Scene, DEFAULT_CHECK_INTERVAL,
    DEFAULT_DT_OUT, DEFAULT_DURATION, DEFAULT_MAX_COLLISIONS, DEFAULT_RELEASE_HEIGHT, DEFAULT_SEED,
    DEFAULT_WINDOW_MAX, PAPER_BATCHES, PAPER_RELEASE_HEIGHTS, PAPER_RELEASE_INTERVAL,
    PAPER_RELEASE_JITTER,
};
use crate::collision::bed::{
    BedConfig, DEFAULT_CREST_LEVEL_IN_D_BED, DEFAULT_MAX_REPEATED_IMPACTS,
    DEFAULT_STOP_APEX_FRACTION,
};
use crate::collision::narrow::ContactRule;
use crate::collision::pair::{AngleLaw, PAPER_MU_LN, PAPER_SIGMA_LN};
use crate::collision::{BedGeometry, BetaLaw, PairModel, ReboundLaw};
use crate::integrators::{Method, MethodSettingError, MethodSettings, Setting};
use crate::physics::flow::DEFAULT_KAPPA;
use crate::physics::forces::{
    DEFAULT_ADDED_MASS_COEFFICIENT, DEFAULT_LIFT_COEFFICIENT, DEFAULT_SAFFMAN_ALPHA,
};
use crate::physics::{
    flume_shear_velocity, numbers, DragLaw, Fluid, ForceSet, Grain, LiftModel, LogLaw, Roughness,
};

impl SceneFile {
    /// Checks every field and builds the scene. The sections are checked in this order, so the
    /// first error reported is the first found: duration, fluid, grains and their release, bed
    /// geometry, flow, forces, bed rebound, collision, integrator, output; then the releases
    /// against the water surface and each other, the derived numbers and the work bounds.
    /// The scene's [`Scene::file`] is this file with every applicable default filled in.
    pub fn validate(&self) -> Result<Scene, SceneError> {
        let seed = self.seed.unwrap_or(DEFAULT_SEED);
        let duration = range(
            "duration",
            self.duration.unwrap_or(DEFAULT_DURATION),
            limits::DURATION,
        )?;
        let fluid = fluid(&self.fluid)?;
        let grain = grain(&self.grains, &fluid)?;
        let (releases, release_jitter) = releases(&self.grains, grain, &fluid)?;
        let count = releases.len();
        let geometry = bed_geometry(&self.bed, grain.diameter)?;
        let flow = flow(&self.flow, &fluid, grain, geometry, &releases)?;
        let forces = forces(&self.forces)?;
        let bed = bed(&self.bed, geometry)?;
        let collision = collision(&self.collision)?;
        let integrator = integrator(&self.integrator)?;
        let trajectories_dt = output(&self.output, duration)?;

        let mut scene = Scene {
            file: self.clone(),
            seed,
            duration,
            fluid,
            grain,
            count,
            releases,
            release_jitter,
            collision,
            flow: flow.profile,
            slope: flow.slope,
            critical_shear_velocity: flow.critical_shear_velocity,
            critical_shear_velocity_source: flow.critical_shear_velocity_source,
            forces,
            bed,
            integrator,
            trajectories_dt,
        };
        let schedule = self.grains.release.schedule.as_deref().unwrap_or("uniform");
        check_releases(&scene, ReleaseFields::of(schedule))?;
        check_derived(&scene)?;
        check_work(&scene)?;
        // Filled in last: the cross checks above name the values as written.
        scene.file = filled(self, &scene);
        if schedule == "list" && self.grains.release.file.is_none() {
            // One copy of the list: the file's (`Scene::release` reads it). (A CSV file's
            // rows are held only as the validated releases.)
            let releases = std::mem::take(&mut scene.releases);
            debug_assert!(releases
                .iter()
                .enumerate()
                .all(|(i, r)| scene.release(i) == *r));
        }
        Ok(scene)
    }
}

/// `[fluid]`: each property in its range, defaults [`Fluid::default`].
fn fluid(f: &FluidSection) -> Result<Fluid, SceneError> {
    let default = Fluid::default();
    Ok(Fluid {
        density: range(
            "fluid.density",
            f.density.unwrap_or(default.density),
            limits::FLUID_DENSITY,
        )?,
        kinematic_viscosity: range(
            "fluid.kinematic_viscosity",
            f.kinematic_viscosity.unwrap_or(default.kinematic_viscosity),
            limits::KINEMATIC_VISCOSITY,
        )?,
        gravity: range(
            "fluid.gravity",
            f.gravity.unwrap_or(default.gravity),
            limits::GRAVITY,
        )?,
    })
}

/// `[grains]` diameter and density (defaults [`Grain::default`]); the grain must sink.
fn grain(g: &GrainsSection, fluid: &Fluid) -> Result<Grain, SceneError> {
    let default = Grain::default();
    let diameter = range(
        "grains.diameter",
        g.diameter.unwrap_or(default.diameter),
        limits::DIAMETER,
    )?;
    let density = range(
        "grains.density",
        g.density.unwrap_or(default.density),
        limits::GRAIN_DENSITY,
    )?;
    if density <= fluid.density {
        return Err(invalid(
            "grains.density",
            density,
            &format!(
                "must exceed fluid.density = {} (specific gravity s > 1): a grain that does not sink does not saltate",
                fluid.density
            ),
        ));
    }
    Ok(Grain { diameter, density })
}

/// `[grains]` count and `[grains.release]`: the release of every grain under its schedule,
/// and the jitter of x (paper schedule, else 0).
fn releases(
    g: &GrainsSection,
    grain: Grain,
    fluid: &Fluid,
) -> Result<(Vec<Release>, f64), SceneError> {
    let Grain { diameter, density } = grain;
    let r = &g.release;
    let schedule = r.schedule.as_deref().unwrap_or("uniform");
    let only = |present: bool, field: &'static str, sched: &str| -> Result<(), SceneError> {
        if present {
            Err(SceneError::Contradiction {
                fields: field,
                reason: format!("used only with schedule = \"{sched}\" (got \"{schedule}\")"),
            })
        } else {
            Ok(())
        }
    };
    match schedule {
        "uniform" | "paper" => {
            only(
                r.grain.is_some(),
                "grains.release.grain, grains.release.schedule",
                "list",
            )?;
            only(
                r.file.is_some(),
                "grains.release.file, grains.release.schedule",
                "list",
            )?;
            let paper = schedule == "paper";
            if !paper {
                only(
                    r.heights.is_some(),
                    "grains.release.heights, grains.release.schedule",
                    "paper",
                )?;
                only(
                    r.jitter.is_some(),
                    "grains.release.jitter, grains.release.schedule",
                    "paper",
                )?;
            }
            let heights = match (&r.heights, paper) {
                (Some(h), _) => h.clone(),
                (None, true) => PAPER_RELEASE_HEIGHTS.to_vec(),
                (None, false) => vec![r.height.unwrap_or(DEFAULT_RELEASE_HEIGHT)],
            };
            if heights.is_empty() {
                return Err(invalid(
                    "grains.release.heights",
                    "[]",
                    "needs at least one height",
                ));
            }
            let height_field = if r.heights.is_some() {
                "grains.release.heights"
            } else {
                "grains.release.height"
            };
            for h in &heights {
                in_range(height_field, *h, limits::RELEASE_HEIGHT)?;
            }
            if paper && r.height.is_some() {
                return Err(SceneError::Contradiction {
                    fields: "grains.release.height, grains.release.schedule",
                    reason: "the paper schedule takes `heights` (one per grain of a batch)".into(),
                });
            }
            let count = g.count.unwrap_or(if paper {
                PAPER_BATCHES * heights.len()
            } else {
                1
            });
            if count == 0 || count > limits::GRAINS_COUNT_MAX {
                return Err(invalid(
                    "grains.count",
                    count,
                    &format!("must be in [1, {}]", limits::GRAINS_COUNT_MAX),
                ));
            }
            if paper && !count.is_multiple_of(heights.len()) {
                return Err(invalid(
                    "grains.count",
                    count,
                    &format!(
                        "must be a multiple of the batch size {} (schedule \"paper\")",
                        heights.len()
                    ),
                ));
            }
            let interval = in_range(
                "grains.release.interval",
                r.interval
                    .unwrap_or(if paper { PAPER_RELEASE_INTERVAL } else { 0.0 }),
                limits::RELEASE_TIME,
            )?;
            let x = finite("grains.release.x", r.x.unwrap_or(0.0))?;
            let u = r.u.map(|u| speed("grains.release.u", u)).transpose()?;
            let w = speed("grains.release.w", r.w.unwrap_or(0.0))?;
            let per = if paper { heights.len() } else { 1 };
            let releases = (0..count)
                .map(|i| Release {
                    t: (i / per) as f64 * interval,
                    x,
                    height: heights[i % heights.len()],
                    u,
                    w,
                    grain: None,
                })
                .collect();
            let jitter = if paper {
                in_range(
                    "grains.release.jitter",
                    r.jitter.unwrap_or(PAPER_RELEASE_JITTER),
                    limits::RELEASE_JITTER,
                )?
            } else {
                0.0
            };
            Ok((releases, jitter))
        }
        "list" => {
            for (present, field) in [
                (r.x.is_some(), "grains.release.x"),
                (r.height.is_some(), "grains.release.height"),
                (r.u.is_some(), "grains.release.u"),
                (r.w.is_some(), "grains.release.w"),
                (r.interval.is_some(), "grains.release.interval"),
                (r.heights.is_some(), "grains.release.heights"),
                (r.jitter.is_some(), "grains.release.jitter"),
            ] {
                if present {
                    return Err(SceneError::Contradiction {
                        fields: "grains.release.*, grains.release.schedule",
                        reason: format!("{field} does not apply to schedule = \"list\": give each grain in [[grains.release.grain]]"),
                    });
                }
            }
            // The grains: the file's tables, or the rows of a CSV file (with each row's line,
            // for the messages).
            let read;
            let (list, lines): (&[ReleaseEntry], Option<(&str, &[u64])>) =
                match (&r.grain, &r.file) {
                    (Some(_), Some(_)) => {
                        return Err(SceneError::Contradiction {
                            fields: "grains.release.grain, grains.release.file",
                            reason: "give the grains either as [[grains.release.grain]] tables or in a CSV file, not both".into(),
                        })
                    }
                    (None, Some(path)) => {
                        read = read_release_file(path)?;
                        (&read.0, Some((path.as_str(), &read.1)))
                    }
                    (grain, None) => (grain.as_deref().unwrap_or(&[]), None),
                };
            if list.is_empty() {
                return Err(SceneError::Contradiction {
                    fields: "grains.release.grain, grains.release.schedule",
                    reason: match lines {
                        Some((path, _)) => format!("schedule = \"list\": the file {} lists no grain (a header row, then one row per grain)", clip(path, MAX_ECHO_CHARS)),
                        None => "schedule = \"list\" needs at least one [[grains.release.grain]] (or a CSV file, grains.release.file)".into(),
                    },
                });
            }
            if let Some(c) = g.count {
                if c != list.len() {
                    return Err(invalid(
                        "grains.count",
                        c,
                        &format!(
                            "must equal the {} listed grains (or be left out)",
                            list.len()
                        ),
                    ));
                }
            }
            let mut releases = Vec::with_capacity(list.len());
            for (i, e) in list.iter().enumerate() {
                // A refused value names its grain (0-based, as the release checks do).
                let release = || -> Result<Release, SceneError> {
                    let own = if e.diameter.is_some() || e.density.is_some() {
                        let d = range(
                            "grains.release.grain.diameter",
                            e.diameter.unwrap_or(diameter),
                            limits::DIAMETER,
                        )?;
                        let rho = range(
                            "grains.release.grain.density",
                            e.density.unwrap_or(density),
                            limits::GRAIN_DENSITY,
                        )?;
                        if rho <= fluid.density {
                            return Err(invalid(
                                "grains.release.grain.density",
                                rho,
                                &format!("must exceed fluid.density = {} (s > 1)", fluid.density),
                            ));
                        }
                        Some(Grain {
                            diameter: d,
                            density: rho,
                        })
                    } else {
                        None
                    };
                    Ok(Release {
                        t: in_range("grains.release.grain.t", e.t, limits::RELEASE_TIME)?,
                        x: finite("grains.release.grain.x", e.x)?,
                        height: in_range(
                            "grains.release.grain.height",
                            e.height,
                            limits::RELEASE_HEIGHT,
                        )?,
                        u: e.u
                            .map(|u| speed("grains.release.grain.u", u))
                            .transpose()?,
                        w: speed("grains.release.grain.w", e.w.unwrap_or(0.0))?,
                        grain: own,
                    })
                };
                releases.push(release().map_err(|err| match lines {
                    Some((path, lines)) => err.at_file_row(i, path, lines[i]),
                    None => err.at_grain(i),
                })?);
            }
            Ok((releases, 0.0))
        }
        other => Err(invalid(
            "grains.release.schedule",
            Quoted(other),
            "must be one of uniform, paper, list",
        )),
    }
}

/// Longest line of a release file (bytes): a row of seven numbers is under 200 B. A file that
/// never ends a line (`/dev/zero`, a binary file named by mistake) is refused at this length
/// instead of read into one record (a new user's trial: 24 GB, then the kernel's OOM killer).
const RELEASE_LINE_MAX: usize = 1 << 16;

/// A reader that fails once a line exceeds [`RELEASE_LINE_MAX`] bytes.
struct LineBound<R> {
    inner: R,
    since_newline: usize,
}

impl<R> LineBound<R> {
    fn new(inner: R) -> Self {
        Self {
            inner,
            since_newline: 0,
        }
    }
}

impl<R: std::io::Read> std::io::Read for LineBound<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        for &b in &buf[..n] {
            if b == b'\n' || b == b'\r' {
                self.since_newline = 0;
            } else {
                self.since_newline += 1;
                if self.since_newline > RELEASE_LINE_MAX {
                    return Err(std::io::Error::other(format!(
                        "a line longer than {RELEASE_LINE_MAX} bytes: not a CSV list of grains"
                    )));
                }
            }
        }
        Ok(n)
    }
}

/// The rows of a `list` release's CSV file (`grains.release.file`), with the line each row
/// starts on. Refuses a file that cannot be read, a header naming an unknown column or
/// missing a required one, a cell that is not a number, and more than
/// [`limits::GRAINS_COUNT_MAX`] rows (read no further).
fn read_release_file(path: &str) -> Result<(Vec<ReleaseEntry>, Vec<u64>), SceneError> {
    let bad = |allowed: String| SceneError::Invalid {
        field: "grains.release.file",
        value: clip(path, MAX_ECHO_CHARS),
        allowed,
    };
    let file = std::fs::File::open(path).map_err(|e| bad(format!("cannot be read: {e}")))?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(LineBound::new(file));
    let headers = rdr
        .headers()
        .map_err(|e| bad(format!("has no header row: {e}")))?
        .clone();
    // The header row itself (line 1), before any row: an unknown or missing column is named
    // there, also in a file without rows (trial 7: a header-only file with an unknown column
    // read "lists no grain").
    if headers.iter().all(str::is_empty) {
        // An empty file: "lists no grain" (the caller's message).
        return Ok((Vec::new(), Vec::new()));
    }
    const COLUMNS: [&str; 7] = ["t", "x", "height", "u", "w", "diameter", "density"];
    let columns = "columns t, x, height, and optionally u, w, diameter, density";
    for (k, h) in headers.iter().enumerate() {
        let h = h.trim_start_matches('\u{feff}');
        if k == 0 && h.starts_with('#') {
            return Err(bad(format!(
                "line 1 is a comment where the header row should be: a release file has no comment lines ({columns})"
            )));
        }
        if !COLUMNS.contains(&h) {
            return Err(bad(format!("line 1: unknown column `{h}` ({columns})")));
        }
        if headers.iter().skip(k + 1).any(|o| o == h) {
            return Err(bad(format!("line 1: column `{h}` twice ({columns})")));
        }
    }
    for required in ["t", "x", "height"] {
        if !headers
            .iter()
            .any(|h| h.trim_start_matches('\u{feff}') == required)
        {
            return Err(bad(format!("line 1: no column `{required}` ({columns})")));
        }
    }
    let (mut entries, mut lines) = (Vec::new(), Vec::new());
    let mut record = csv::StringRecord::new();
    loop {
        match rdr.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                return Err(bad(match e.kind() {
                    csv::ErrorKind::UnequalLengths {
                        expected_len,
                        len,
                        pos,
                    } => format!(
                        "line {}: {len} cells where the header row (the first line) names {expected_len} columns (t, x, height, and optionally u, w, diameter, density; no comment lines)",
                        pos.as_ref().map_or(0, |p| p.line())
                    ),
                    _ => format!("is not CSV: {e}"),
                }))
            }
        }
        let line = record.position().map_or(0, |p| p.line());
        if entries.len() == limits::GRAINS_COUNT_MAX {
            return Err(bad(format!(
                "lists more than {} grains (line {line}): the most a scene takes",
                limits::GRAINS_COUNT_MAX
            )));
        }
        let e: ReleaseEntry = record
            .deserialize(Some(&headers))
            .map_err(|e| {
                let what = match e.kind() {
                    csv::ErrorKind::Deserialize { err, .. } => match err.field() {
                        Some(k) => format!(
                            "column {}: {}",
                            headers.get(k as usize).unwrap_or("?"),
                            err.kind()
                        ),
                        None => err.kind().to_string(),
                    },
                    other => format!("{other:?}"),
                };
                bad(format!(
                    "line {line}: {what} (columns t, x, height, and optionally u, w, diameter, density)"
                ))
            })?;
        entries.push(e);
        lines.push(line);
    }
    Ok((entries, lines))
}

/// `[bed]` geometry (checked before the flow: the roughness height defaults to the bed grain
/// size). Defaults: D_bed the grain diameter `d`, crest level
/// [`DEFAULT_CREST_LEVEL_IN_D_BED`] · D_bed.
fn bed_geometry(b: &BedSection, d: f64) -> Result<BedGeometry, SceneError> {
    let d_bed = range("bed.diameter", b.diameter.unwrap_or(d), limits::DIAMETER)?;
    let (lo, hi) = limits::CREST_LEVEL_IN_D_BED;
    let crest = in_range(
        "bed.crest_level",
        b.crest_level
            .unwrap_or(DEFAULT_CREST_LEVEL_IN_D_BED * d_bed),
        (lo * d_bed, hi * d_bed),
    )?;
    Ok(BedGeometry {
        diameter: d_bed,
        crest_level: crest,
    })
}

/// `[flow]` as validated.
struct FlowParts {
    profile: LogLaw,
    slope: f64,
    critical_shear_velocity: f64,
    critical_shear_velocity_source: &'static str,
}

/// `[flow]`: u* (given or from the flume), the depth above every released grain, the
/// roughness rule and its keys, z0 below the take-off centre, u*c (given or van Rijn's).
fn flow(
    fl: &FlowSection,
    fluid: &Fluid,
    grain: Grain,
    geometry: BedGeometry,
    releases: &[Release],
) -> Result<FlowParts, SceneError> {
    let diameter = grain.diameter;
    let slope = in_range("flow.slope", fl.slope.unwrap_or(0.0), limits::SLOPE)?;
    let kappa = in_range(
        "flow.kappa",
        fl.kappa.unwrap_or(DEFAULT_KAPPA),
        limits::KAPPA,
    )?;
    let depth = fl
        .depth
        .map(|h| range("flow.depth", h, limits::DEPTH))
        .transpose()?;
    if let Some(h) = depth {
        // The largest grain, and which listed grain it is (`None`: the scene's own size).
        let (who, d_max) = releases
            .iter()
            .enumerate()
            .filter_map(|(i, r)| r.grain.map(|g| (Some(i), g.diameter)))
            .fold((None, diameter), |a, b| if b.1 > a.1 { b } else { a });
        let needed = geometry.takeoff_height(d_max) + 0.5 * d_max;
        if h <= needed {
            // A listed grain larger than the scene's names itself (a trial saw only
            // `flow.depth` for a list grain of 0.06 m in 0.05 m of water).
            let whose = match who {
                Some(i) => {
                    format!(" of grain {i} (grains.release.grain[{i}].diameter = {d_max} m)")
                }
                None => String::new(),
            };
            return Err(invalid(
                "flow.depth",
                h,
                &format!(
                    "must exceed the crest level plus one grain diameter{whose} ({} m)",
                    six_digits(needed)
                ),
            ));
        }
    }
    let shear_velocity = match (fl.shear_velocity, fl.flume_width) {
        (Some(_), Some(_)) => {
            return Err(SceneError::Contradiction {
                fields: "flow.shear_velocity, flow.flume_width",
                reason: "give the shear velocity or the flume geometry (flume_width with depth \
                         and slope), not both: one of the two values of u* would be ignored"
                    .into(),
            })
        }
        (Some(u), None) => range("flow.shear_velocity", u, limits::SHEAR_VELOCITY)?,
        (None, Some(b)) => {
            let b = range("flow.flume_width", b, limits::FLUME_WIDTH)?;
            let h = depth.ok_or(SceneError::Contradiction {
                fields: "flow.flume_width, flow.depth",
                reason: "u* from the flume geometry needs the depth too".into(),
            })?;
            if slope <= 0.0 {
                return Err(invalid(
                    "flow.slope",
                    slope,
                    "must be > 0 when u* comes from the flume geometry",
                ));
            }
            flume_shear_velocity(fluid.gravity, b, h, slope)
        }
        (None, None) => {
            return Err(SceneError::Contradiction {
                fields: "flow.shear_velocity, flow.flume_width",
                reason: "give the shear velocity, or the flume width with depth and slope".into(),
            })
        }
    };
    let ks = range(
        "flow.roughness_height",
        fl.roughness_height.unwrap_or(geometry.diameter),
        limits::ROUGHNESS_HEIGHT,
    )?;
    let roughness_name = fl.roughness.as_deref().unwrap_or("rough");
    let roughness = match roughness_name {
        "rough" => Roughness::Rough,
        "van_rijn" => Roughness::VanRijn,
        "fitted" => Roughness::FittedToMeanVelocity(range(
            "flow.mean_velocity",
            fl.mean_velocity.ok_or(SceneError::Contradiction {
                fields: "flow.roughness, flow.mean_velocity",
                reason: "roughness = \"fitted\" needs mean_velocity".into(),
            })?,
            limits::MEAN_VELOCITY,
        )?),
        "given" => Roughness::Given(range(
            "flow.z0",
            fl.z0.ok_or(SceneError::Contradiction {
                fields: "flow.roughness, flow.z0",
                reason: "roughness = \"given\" needs z0".into(),
            })?,
            limits::Z0,
        )?),
        other => {
            return Err(invalid(
                "flow.roughness",
                Quoted(other),
                "must be one of rough, van_rijn, fitted, given",
            ))
        }
    };
    if fl.z0.is_some() && roughness_name != "given" {
        return Err(SceneError::Contradiction {
            fields: "flow.z0, flow.roughness",
            reason: format!(
                "z0 is used only with roughness = \"given\" (got \"{roughness_name}\")"
            ),
        });
    }
    // Also when `roughness` is left out (it defaults to "rough"): a mean velocity that the
    // scene would not use was accepted and ignored, and a user who forgot `roughness =
    // "fitted"` got the default z0 without a word (found by a trial).
    if fl.mean_velocity.is_some() && roughness_name != "fitted" {
        let got = if fl.roughness.is_some() {
            format!("got \"{roughness_name}\"")
        } else {
            "roughness is left out: \"rough\", z0 = ks/30".to_string()
        };
        return Err(SceneError::Contradiction {
            fields: "flow.mean_velocity, flow.roughness",
            reason: format!("mean_velocity is used only with roughness = \"fitted\" ({got})"),
        });
    }
    let profile = LogLaw::with_roughness(
        shear_velocity,
        kappa,
        roughness,
        ks,
        fluid.kinematic_viscosity,
        depth,
    )
    .map_err(|e| {
        invalid(
            "flow.mean_velocity",
            fl.mean_velocity.unwrap_or(f64::NAN),
            &e.to_string(),
        )
    })?;
    let centre = geometry.crest_level + 0.5 * diameter;
    if profile.z0 >= centre {
        // Named by the key that set z0 (a roughness height the user gave was reported as
        // `flow.z0`, a key not in the scene; found by a trial).
        let reason = |what: &str| {
            format!(
                "{what}z0 = {} m, which must lie below the grain centre at take-off (crest \
                 level + D/2 = {} m)",
                six_digits(profile.z0),
                six_digits(centre)
            )
        };
        return Err(match roughness {
            Roughness::Given(z0) => invalid("flow.z0", z0, &reason("")),
            Roughness::FittedToMeanVelocity(u) => invalid(
                "flow.mean_velocity",
                u,
                &reason("gives (fitted to the mean velocity) "),
            ),
            Roughness::Rough | Roughness::VanRijn => invalid(
                "flow.roughness_height",
                ks,
                &reason(&format!("gives (roughness = \"{roughness_name}\") ")),
            ),
        });
    }
    // The surface: reflecting (the profile keeps its depth: velocity cap, reflections) or
    // absent (the depth has set u* and any fitted z0; the log law goes on above it).
    let profile = match (fl.surface.as_deref(), depth) {
        (None | Some("reflecting"), _) => profile,
        (Some("absent"), Some(_)) => {
            LogLaw::new(profile.shear_velocity, profile.kappa, profile.z0, None)
        }
        (Some("absent"), None) => {
            return Err(SceneError::Contradiction {
                fields: "flow.surface, flow.depth",
                reason: "surface = \"absent\" needs a depth (without one there is no surface)"
                    .into(),
            })
        }
        (Some(other), _) => {
            return Err(invalid(
                "flow.surface",
                Quoted(other),
                "must be one of reflecting, absent",
            ))
        }
    };
    if fl.surface.as_deref() == Some("reflecting") && depth.is_none() {
        return Err(SceneError::Contradiction {
            fields: "flow.surface, flow.depth",
            reason: "surface = \"reflecting\" needs a depth".into(),
        });
    }
    let (critical_shear_velocity, critical_shear_velocity_source) = match fl.critical_shear_velocity
    {
        Some(u) => (
            range("flow.critical_shear_velocity", u, limits::SHEAR_VELOCITY)?,
            "scene",
        ),
        None => (
            numbers::critical_shear_velocity_van_rijn(&grain, fluid),
            "van_rijn_1984",
        ),
    };
    Ok(FlowParts {
        profile,
        slope,
        critical_shear_velocity,
        critical_shear_velocity_source,
    })
}

/// `[forces]`: the drag law, the lift model and their keys, added mass. Defaults from
/// [`crate::physics::forces`].
fn forces(fo: &ForcesSection) -> Result<ForceSet, SceneError> {
    let drag = match fo.drag.as_deref().unwrap_or("clift_gauvin") {
        "clift_gauvin" => DragLaw::CliftGauvin,
        "schiller_naumann" => DragLaw::SchillerNaumann,
        "constant" => DragLaw::Constant(in_range(
            "forces.drag_coefficient",
            fo.drag_coefficient.ok_or(SceneError::Contradiction {
                fields: "forces.drag, forces.drag_coefficient",
                reason: "drag = \"constant\" needs drag_coefficient".into(),
            })?,
            limits::DRAG_COEFFICIENT,
        )?),
        other => {
            return Err(invalid(
                "forces.drag",
                Quoted(other),
                "must be one of clift_gauvin, schiller_naumann, constant",
            ))
        }
    };
    if fo.drag_coefficient.is_some() && !matches!(drag, DragLaw::Constant(_)) {
        return Err(SceneError::Contradiction {
            fields: "forces.drag_coefficient, forces.drag",
            reason: "drag_coefficient is used only with drag = \"constant\"".into(),
        });
    }
    let lift_name = fo.lift.as_deref().unwrap_or("wiberg_smith");
    let lift = match lift_name {
        "wiberg_smith" => LiftModel::WibergSmith {
            coefficient: in_range(
                "forces.lift_coefficient",
                fo.lift_coefficient.unwrap_or(DEFAULT_LIFT_COEFFICIENT),
                limits::LIFT_COEFFICIENT,
            )?,
        },
        "saffman" => LiftModel::Saffman {
            alpha: in_range(
                "forces.saffman_alpha",
                fo.saffman_alpha.unwrap_or(DEFAULT_SAFFMAN_ALPHA),
                limits::SAFFMAN_ALPHA,
            )?,
        },
        "none" => LiftModel::None,
        other => {
            return Err(invalid(
                "forces.lift",
                Quoted(other),
                "must be one of wiberg_smith, saffman, none",
            ))
        }
    };
    if fo.lift_coefficient.is_some() && lift_name != "wiberg_smith" {
        return Err(SceneError::Contradiction {
            fields: "forces.lift_coefficient, forces.lift",
            reason: format!(
                "lift_coefficient is used only with lift = \"wiberg_smith\" (got \"{lift_name}\")"
            ),
        });
    }
    if fo.saffman_alpha.is_some() && lift_name != "saffman" {
        return Err(SceneError::Contradiction {
            fields: "forces.saffman_alpha, forces.lift",
            reason: format!(
                "saffman_alpha is used only with lift = \"saffman\" (got \"{lift_name}\")"
            ),
        });
    }
    Ok(ForceSet {
        drag,
        lift,
        added_mass_coefficient: in_range(
            "forces.added_mass_coefficient",
            fo.added_mass_coefficient
                .unwrap_or(DEFAULT_ADDED_MASS_COEFFICIENT),
            limits::ADDED_MASS_COEFFICIENT,
        )?,
    })
}

/// `[bed]` model, rebound and stop rule, on the validated `geometry`. Defaults from
/// [`crate::collision::bed`] and [`ReboundLaw::default`].
fn bed(b: &BedSection, geometry: BedGeometry) -> Result<BedConfig, SceneError> {
    let rebound = ReboundLaw::default();
    Ok(BedConfig {
        model: b.model.unwrap_or_default(),
        geometry,
        rebound: ReboundLaw {
            restitution: in_range(
                "bed.restitution",
                b.restitution.unwrap_or(rebound.restitution),
                limits::RESTITUTION,
            )?,
            friction: in_range(
                "bed.friction",
                b.friction.unwrap_or(rebound.friction),
                limits::FRICTION,
            )?,
            stokes_damping: b.stokes_damping.unwrap_or(rebound.stokes_damping),
        },
        stop_apex_fraction: range(
            "bed.stop_apex_fraction",
            b.stop_apex_fraction.unwrap_or(DEFAULT_STOP_APEX_FRACTION),
            limits::STOP_APEX_FRACTION,
        )?,
        max_repeated_impacts: {
            let m = b
                .max_repeated_impacts
                .unwrap_or(DEFAULT_MAX_REPEATED_IMPACTS);
            let (lo, hi) = limits::MAX_REPEATED_IMPACTS;
            if !(lo..=hi).contains(&m) {
                return Err(invalid(
                    "bed.max_repeated_impacts",
                    m,
                    &format!("must be in [{lo}, {hi}]"),
                ));
            }
            m
        },
        on_stop: b.on_stop.unwrap_or_default(),
    })
}

/// `[collision]`: the model, the law of β and its keys, the window. `None`: no grain–grain
/// collisions (then no other key may be given).
fn collision(c: &CollisionSection) -> Result<Option<CollisionConfig>, SceneError> {
    match c.model.as_deref().unwrap_or("none") {
        "none" => {
            if c.beta.is_some()
                || c.beta_mu_ln.is_some()
                || c.beta_sigma_ln.is_some()
                || c.beta_max.is_some()
                || c.beta_constant.is_some()
                || c.window_max.is_some()
                || c.angle.is_some()
                || c.contact.is_some()
                || c.check_interval.is_some()
                || c.exclusion.is_some()
                || c.max_collisions.is_some()
            {
                return Err(SceneError::Contradiction {
                    fields: "collision.*, collision.model",
                    reason: "collision options need model = \"paper\" or \"geometric\"".into(),
                });
            }
            Ok(None)
        }
        m @ ("paper" | "geometric") => {
            let model = if m == "paper" {
                PairModel::Paper
            } else {
                PairModel::Geometric
            };
            let beta = match c.beta.as_deref().unwrap_or("lognormal") {
                "lognormal" => {
                    if c.beta_constant.is_some() {
                        return Err(SceneError::Contradiction {
                            fields: "collision.beta_constant, collision.beta",
                            reason: "beta_constant is used only with beta = \"constant\"".into(),
                        });
                    }
                    BetaLaw::LogNormal {
                        mu_ln: in_range(
                            "collision.beta_mu_ln",
                            c.beta_mu_ln.unwrap_or(PAPER_MU_LN),
                            limits::BETA_MU_LN,
                        )?,
                        sigma_ln: in_range(
                            "collision.beta_sigma_ln",
                            c.beta_sigma_ln.unwrap_or(PAPER_SIGMA_LN),
                            limits::BETA_SIGMA_LN,
                        )?,
                        max: match c.beta_max {
                            // `inf` is the absent cap, written out (a sweep axis over caps
                            // names it as a value).
                            Some(b) if b == f64::INFINITY => f64::INFINITY,
                            Some(b) => in_range("collision.beta_max", b, limits::BETA_MAX)
                                .map_err(|_| {
                                    invalid(
                                        "collision.beta_max",
                                        b,
                                        &format!(
                                            "must be in [{}, {}], or inf (no cap)",
                                            num(limits::BETA_MAX.0),
                                            num(limits::BETA_MAX.1)
                                        ),
                                    )
                                })?,
                            None => f64::INFINITY,
                        },
                    }
                }
                "constant" => {
                    if c.beta_mu_ln.is_some() || c.beta_sigma_ln.is_some() || c.beta_max.is_some() {
                        return Err(SceneError::Contradiction {
                            fields: "collision.beta_mu_ln/beta_sigma_ln/beta_max, collision.beta",
                            reason: "lognormal parameters do not apply to beta = \"constant\""
                                .into(),
                        });
                    }
                    BetaLaw::Constant(in_range(
                        "collision.beta_constant",
                        c.beta_constant.ok_or(SceneError::Contradiction {
                            fields: "collision.beta, collision.beta_constant",
                            reason: "beta = \"constant\" needs beta_constant".into(),
                        })?,
                        limits::BETA_CONSTANT,
                    )?)
                }
                other => {
                    return Err(invalid(
                        "collision.beta",
                        Quoted(other),
                        "must be one of lognormal, constant",
                    ))
                }
            };
            let angle = match c.angle.as_deref() {
                None => AngleLaw::default(),
                Some(name) => {
                    let law = AngleLaw::from_name(name).ok_or_else(|| {
                        invalid(
                            "collision.angle",
                            Quoted(name),
                            &format!("must be one of {}", AngleLaw::NAMES.join(", ")),
                        )
                    })?;
                    if model != PairModel::Paper {
                        return Err(SceneError::Contradiction {
                            fields: "collision.angle, collision.model",
                            reason: "the collision angle is drawn only by model = \"paper\" \
                                     (geometric takes the line of centres)"
                                .into(),
                        });
                    }
                    law
                }
            };
            let contact = match c.contact.as_deref().unwrap_or("located") {
                "located" => {
                    if c.check_interval.is_some() {
                        return Err(SceneError::Contradiction {
                            fields: "collision.check_interval, collision.contact",
                            reason: "check_interval is used only with contact = \"fixed_step\""
                                .into(),
                        });
                    }
                    ContactRule::Located
                }
                "fixed_step" => ContactRule::FixedStep {
                    interval: in_range(
                        "collision.check_interval",
                        c.check_interval.unwrap_or(DEFAULT_CHECK_INTERVAL),
                        limits::CHECK_INTERVAL,
                    )?,
                },
                other => {
                    return Err(invalid(
                        "collision.contact",
                        Quoted(other),
                        "must be one of located, fixed_step",
                    ))
                }
            };
            let exclude_until_separated = match c.exclusion.as_deref().unwrap_or("until_separated")
            {
                "until_separated" => true,
                "none" => {
                    if contact == ContactRule::Located {
                        return Err(SceneError::Contradiction {
                            fields: "collision.exclusion, collision.contact",
                            reason: "exclusion = \"none\" needs contact = \"fixed_step\": a \
                                     located contact leaves the pair touching, and without \
                                     exclusion it would collide again at the same instant"
                                .into(),
                        });
                    }
                    false
                }
                other => {
                    return Err(invalid(
                        "collision.exclusion",
                        Quoted(other),
                        "must be one of until_separated, none",
                    ))
                }
            };
            let max_collisions = c.max_collisions.unwrap_or(DEFAULT_MAX_COLLISIONS);
            let (lo, hi) = limits::MAX_COLLISIONS;
            if !(lo..=hi).contains(&max_collisions) {
                return Err(invalid(
                    "collision.max_collisions",
                    max_collisions as usize,
                    &format!("must be in [{lo}, {hi}]"),
                ));
            }
            Ok(Some(CollisionConfig {
                model,
                beta,
                max_collisions,
                window_max: in_range(
                    "collision.window_max",
                    c.window_max.unwrap_or(DEFAULT_WINDOW_MAX),
                    limits::WINDOW_MAX,
                )?,
                angle,
                contact,
                exclude_until_separated,
            }))
        }
        other => Err(invalid(
            "collision.model",
            Quoted(other),
            "must be one of none, paper, geometric",
        )),
    }
}

/// `[integrator]`: the method and its keys, built by [`Method::from_settings`] (the one
/// method choice; defaults from [`crate::integrators`]: `DEFAULT_RTOL`, `ATOL_PER_RTOL`,
/// `DEFAULT_DT`), then range-checked against [`limits::RTOL`], [`limits::ATOL`] and
/// [`limits::DT`].
fn integrator(section: &IntegratorSection) -> Result<IntegratorChoice, SceneError> {
    let it = section;
    let name = it.method.as_deref().unwrap_or("dopri5");
    let settings = MethodSettings {
        rtol: it.rtol,
        atol: it.atol,
        dt: it.dt,
        implicit: it.implicit.as_deref(),
    };
    let method = Method::from_settings(name, settings).map_err(|e| match e {
        MethodSettingError::NotApplicable {
            setting: Setting::Implicit,
            ..
        } => SceneError::Contradiction {
            fields: "integrator.implicit, integrator.method",
            reason: "implicit applies to verlet only".into(),
        },
        MethodSettingError::NotApplicable {
            method,
            setting: Setting::Dt,
        } => SceneError::Contradiction {
            fields: "integrator.dt, integrator.method",
            reason: format!("{method} is adaptive: give rtol/atol, not dt"),
        },
        MethodSettingError::NotApplicable { method, .. } => SceneError::Contradiction {
            fields: "integrator.rtol/atol, integrator.method",
            reason: format!("{method} has a fixed step: give dt, not rtol/atol"),
        },
        MethodSettingError::UnknownImplicit { value } => invalid(
            "integrator.implicit",
            Quoted(value.as_str()),
            "must be one of fixed_point, newton",
        ),
        _ => invalid(
            "integrator.method",
            Quoted(name),
            &format!("must be one of {}", Method::NAMES.join(", ")),
        ),
    })?;
    if let Some((rtol, atol)) = method.tolerances() {
        in_range("integrator.rtol", rtol, limits::RTOL)?;
        in_range("integrator.atol", atol, limits::ATOL)?;
    }
    if let Some(dt) = method.fixed_step() {
        in_range("integrator.dt", dt, limits::DT)?;
    }
    Ok(method)
}

/// `[output]`: the trajectory sampling interval, if trajectories are written.
fn output(o: &OutputSection, duration: f64) -> Result<Option<f64>, SceneError> {
    if o.trajectories.unwrap_or(false) {
        Ok(Some(in_range(
            "output.dt_out",
            o.dt_out.unwrap_or(DEFAULT_DT_OUT),
            (limits::DT_OUT_MIN, duration),
        )?))
    } else {
        if o.dt_out.is_some() {
            return Err(SceneError::Contradiction {
                fields: "output.dt_out, output.trajectories",
                reason: "dt_out is used only with trajectories = true".into(),
            });
        }
        Ok(None)
    }
}

/// `file` with every default the validator applied written out, from the validated `scene`:
/// see [`Scene::file`] for which keys stay as written.
fn filled(file: &SceneFile, scene: &Scene) -> SceneFile {
    let mut f = file.clone();
    f.seed = Some(scene.seed);
    f.duration = Some(scene.duration);
    f.fluid = FluidSection {
        density: Some(scene.fluid.density),
        kinematic_viscosity: Some(scene.fluid.kinematic_viscosity),
        gravity: Some(scene.fluid.gravity),
    };

    let g = &mut f.grains;
    g.diameter = Some(scene.grain.diameter);
    g.density = Some(scene.grain.density);
    g.count = Some(scene.count);
    let r = &mut g.release;
    match r.schedule.get_or_insert_with(|| "uniform".into()).as_str() {
        "list" => {
            for e in r.grain.iter_mut().flatten() {
                e.w.get_or_insert(0.0);
            }
        }
        "paper" => {
            r.heights
                .get_or_insert_with(|| PAPER_RELEASE_HEIGHTS.to_vec());
            r.interval.get_or_insert(PAPER_RELEASE_INTERVAL);
            r.x.get_or_insert(0.0);
            r.jitter = Some(scene.release_jitter);
        }
        _ => {
            r.height.get_or_insert(DEFAULT_RELEASE_HEIGHT);
            r.interval.get_or_insert(0.0);
            r.x.get_or_insert(0.0);
            r.w.get_or_insert(0.0);
        }
    }

    let b = &scene.bed;
    f.bed = BedSection {
        model: Some(b.model),
        diameter: Some(b.geometry.diameter),
        crest_level: Some(b.geometry.crest_level),
        restitution: Some(b.rebound.restitution),
        friction: Some(b.rebound.friction),
        stokes_damping: Some(b.rebound.stokes_damping),
        stop_apex_fraction: Some(b.stop_apex_fraction),
        max_repeated_impacts: Some(b.max_repeated_impacts),
        on_stop: Some(b.on_stop),
    };

    let fl = &mut f.flow;
    fl.slope = Some(scene.slope);
    if fl.depth.is_some() {
        fl.surface = Some(
            if scene.flow.depth.is_some() {
                "reflecting"
            } else {
                "absent"
            }
            .into(),
        );
    }
    fl.kappa = Some(scene.flow.kappa);
    fl.roughness_height.get_or_insert(b.geometry.diameter);
    // A mean velocity comes only with roughness = "fitted" (refused otherwise).
    fl.roughness.get_or_insert_with(|| "rough".into());

    let c = &mut f.collision;
    match scene.collision {
        None => {
            c.model = Some("none".into());
        }
        Some(cc) => {
            if let BetaLaw::LogNormal {
                mu_ln, sigma_ln, ..
            } = cc.beta
            {
                c.beta.get_or_insert_with(|| "lognormal".into());
                c.beta_mu_ln = Some(mu_ln);
                c.beta_sigma_ln = Some(sigma_ln);
            }
            c.window_max = Some(cc.window_max);
            if cc.model == PairModel::Paper {
                c.angle = Some(cc.angle.name().into());
            }
            match cc.contact {
                ContactRule::Located => c.contact = Some("located".into()),
                ContactRule::FixedStep { interval } => {
                    c.contact = Some("fixed_step".into());
                    c.check_interval = Some(interval);
                }
            }
            c.max_collisions = Some(cc.max_collisions);
            c.exclusion = Some(
                if cc.exclude_until_separated {
                    "until_separated"
                } else {
                    "none"
                }
                .into(),
            );
        }
    }

    let fo = &mut f.forces;
    fo.drag.get_or_insert_with(|| "clift_gauvin".into());
    fo.lift.get_or_insert_with(|| "wiberg_smith".into());
    match scene.forces.lift {
        LiftModel::WibergSmith { coefficient } => fo.lift_coefficient = Some(coefficient),
        LiftModel::Saffman { alpha } => fo.saffman_alpha = Some(alpha),
        LiftModel::None => {}
    }
    fo.added_mass_coefficient = Some(scene.forces.added_mass_coefficient);

    f.integrator = IntegratorSection::from_method(&scene.integrator);

    f.output = OutputSection {
        trajectories: Some(scene.trajectories_dt.is_some()),
        dt_out: scene.trajectories_dt,
    };
    f
}

/// The TOML paths of a release's fields under its schedule.
#[derive(Clone, Copy)]
struct ReleaseFields {
    t: &'static str,
    x: &'static str,
    height: &'static str,
    list: bool,
}

impl ReleaseFields {
    fn of(schedule: &str) -> Self {
        match schedule {
            "list" => Self {
                t: "grains.release.grain.t",
                x: "grains.release.grain.x",
                height: "grains.release.grain.height",
                list: true,
            },
            "paper" => Self {
                t: "grains.release.interval",
                x: "grains.release.x",
                height: "grains.release.heights",
                list: false,
            },
            _ => Self {
                t: "grains.release.interval",
                x: "grains.release.x",
                height: "grains.release.height",
                list: false,
            },
        }
    }
}

/// Where each grain starts: its top below the water surface, |x| and the time it lives to
/// within [`limits`], and, with a collision model, no two grains released at the same time
/// overlapping (centre distance below the contact distance (D_a + D_b)/2). Grains released at
/// different times are not compared: the earlier one has moved on.
fn check_releases(scene: &Scene, f: ReleaseFields) -> Result<(), SceneError> {
    let geometry = scene.bed.geometry;
    let which = |i: usize| {
        if f.list {
            format!("grain {i}: ")
        } else {
            String::new()
        }
    };
    for (i, r) in scene.releases.iter().enumerate() {
        let d = scene.grain_of(i).diameter;
        if let Some(h) = scene.flow.depth {
            // Centre at Δ + D/2 + height·D (`sim::release_state`), top D/2 above it.
            let top = geometry.takeoff_height(d) + r.height * d + 0.5 * d;
            if !(top < h) {
                let max = (h - geometry.takeoff_height(d) - 0.5 * d) / d;
                // The exact edge (trial 12: the bound itself refused, the next double below it
                // accepted), with its rounded reading where the two differ (trial 17: "height <
                // 1.7999999999999998" for 1.8).
                let round = super::error::sig(max, 12);
                let about = if round == format!("{max}") {
                    String::new()
                } else {
                    format!("about {round}; ")
                };
                return Err(invalid(
                    f.height,
                    r.height,
                    &format!(
                        "{}the grain's top (crest level + D + height·D = {top} m) must be below the water surface (flow.depth = {h} m): height < {max} ({about}in D = {d} m)",
                        which(i)
                    ),
                ));
            }
        }
        let x_max = limits::RELEASE_X_MAX_IN_D * d;
        if !(r.x.abs() <= x_max) {
            return Err(invalid(
                f.x,
                r.x,
                &format!(
                    "{}|x| must be <= {x_max:e} m (10⁶ D: beyond it f64 loses 1e-9 of a hop)",
                    which(i)
                ),
            ));
        }
        if !(r.t + scene.duration <= limits::TIME_MAX) {
            let value = if f.list {
                r.t
            } else {
                scene.file.grains.release.interval.unwrap_or(f64::NAN)
            };
            return Err(invalid(
                f.t,
                value,
                &format!(
                    "grain {i} is released at {} s; release time + duration ({} s) must be <= {:e} s (beyond it f64 time loses 1e-9 of a hop)",
                    r.t,
                    scene.duration,
                    limits::TIME_MAX
                ),
            ));
        }
    }
    if scene.collision.is_some() && scene.count > 1 {
        check_overlaps(scene, f)?;
    }
    Ok(())
}

/// Grains released at the same time must not overlap. Sorted by (t, x), each grain is compared
/// with the later ones of its time whose x is within the largest contact distance.
fn check_overlaps(scene: &Scene, f: ReleaseFields) -> Result<(), SceneError> {
    let n = scene.count;
    let centre = |i: usize| {
        let r = &scene.releases[i];
        let d = scene.grain_of(i).diameter;
        (r.x, scene.bed.geometry.takeoff_height(d) + r.height * d, d)
    };
    let d_max = (0..n)
        .map(|i| scene.grain_of(i).diameter)
        .fold(0.0, f64::max);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        let (ra, rb) = (&scene.releases[a], &scene.releases[b]);
        ra.t.total_cmp(&rb.t).then(ra.x.total_cmp(&rb.x))
    });
    for (k, &a) in order.iter().enumerate() {
        let (xa, za, da) = centre(a);
        for &b in &order[k + 1..] {
            if scene.releases[b].t != scene.releases[a].t || scene.releases[b].x - xa > d_max {
                break;
            }
            let (xb, zb, db) = centre(b);
            let dist = (xb - xa).hypot(zb - za);
            let contact = 0.5 * (da + db);
            // Touching counts: a gap that starts at zero is not seen as a contact.
            if dist <= contact {
                let (lo, hi) = (a.min(b), a.max(b));
                let field = if f.list {
                    "grains.release.grain, collision.model"
                } else if scene.releases[a].height == scene.releases[b].height {
                    "grains.release.interval, collision.model"
                } else {
                    "grains.release.heights, collision.model"
                };
                return Err(SceneError::Contradiction {
                    fields: field,
                    reason: format!(
                        "grains {lo} and {hi} are released at the same time t = {} s with their centres {} m apart, not more than the contact distance (D_a + D_b)/2 = {} m: with a collision model, grains must not start overlapping or touching (give them distinct positions{})",
                        scene.releases[a].t,
                        six_digits(dist),
                        six_digits(contact),
                        if f.list { "" } else { ", or an interval long enough for each grain to leave the release point" }
                    ),
                });
            }
        }
    }
    Ok(())
}

/// The derived numbers every run uses must be finite and positive; each failure names the
/// field most responsible. With every field inside [`limits`] these hold; the check is the
/// backstop that keeps `null` out of `summary.json`.
fn check_derived(scene: &Scene) -> Result<(), SceneError> {
    let fluid = &scene.fluid;
    let bad = |field: &'static str, value: f64, what: &str, v: f64| {
        invalid(
            field,
            value,
            &format!("gives a non-finite or non-positive {what} ({v}); choose a value inside its documented range"),
        )
    };
    let mut grains = vec![(scene.grain, "grains.diameter", "grains.density")];
    for r in &scene.releases {
        if let Some(g) = r.grain {
            grains.push((
                g,
                "grains.release.grain.diameter",
                "grains.release.grain.density",
            ));
        }
    }
    for (g, d_field, rho_field) in grains {
        let mass = g.mass();
        if !(mass.is_finite() && mass > 0.0) {
            return Err(bad(d_field, g.diameter, "grain mass", mass));
        }
        let weight = (g.density - fluid.density) * g.volume() * fluid.gravity;
        if !(weight.is_finite() && weight > 0.0) {
            return Err(bad(rho_field, g.density, "submerged weight", weight));
        }
        let ds = numbers::d_star(&g, fluid);
        if !(ds.is_finite() && ds > 0.0) {
            return Err(bad(d_field, g.diameter, "D*", ds));
        }
        let theta = numbers::shields(&g, fluid, scene.flow.shear_velocity);
        if !(theta.is_finite() && theta > 0.0) {
            return Err(bad(
                "flow.shear_velocity",
                scene.flow.shear_velocity,
                "Shields number θ",
                theta,
            ));
        }
        match numbers::settling_velocity(&g, fluid, scene.forces.drag) {
            Ok(ws) if ws.is_finite() && ws > 0.0 => {}
            Ok(ws) => return Err(bad(d_field, g.diameter, "settling velocity", ws)),
            Err(e) => {
                return Err(invalid(
                    d_field,
                    g.diameter,
                    &format!("no settling velocity: {e}"),
                ))
            }
        }
    }
    let z0 = scene.flow.z0;
    if !(z0.is_finite() && z0 > 0.0) {
        let field = match scene.file.flow.roughness.as_deref() {
            Some("given") => "flow.z0",
            Some("fitted") => "flow.mean_velocity",
            _ => "flow.roughness_height",
        };
        return Err(bad(field, z0, "roughness length z0", z0));
    }
    let top = scene
        .flow
        .depth
        .unwrap_or(scene.bed.geometry.crest_level + 100.0 * scene.grain.diameter);
    let u_top = scene.flow.velocity(top);
    if !u_top.is_finite() {
        return Err(bad(
            "flow.shear_velocity",
            scene.flow.shear_velocity,
            "flow velocity",
            u_top,
        ));
    }
    let uc = scene.critical_shear_velocity;
    let t_star = numbers::transport_stage(scene.flow.shear_velocity, uc);
    if !(uc.is_finite() && uc > 0.0 && t_star.is_finite()) {
        return Err(bad(
            "flow.critical_shear_velocity",
            uc,
            "critical shear velocity or T*",
            uc,
        ));
    }
    Ok(())
}

/// Bounds the work up front (see [`limits`]): grains × duration, steps of a fixed-step method,
/// trajectory samples and the memory of a world with collisions. Each refusal gives the
/// estimate and the field to change.
fn check_work(scene: &Scene) -> Result<(), SceneError> {
    let n = scene.count as f64;
    if scene.collision.is_some() {
        let bytes = n * limits::WORLD_BYTES_PER_GRAIN;
        if bytes > limits::WORLD_BYTES_MAX {
            return Err(invalid("grains.count", scene.count, &{
                let (need, limit) = super::apart(bytes / 1e9, limits::WORLD_BYTES_MAX / 1e9);
                format!(
                        "with a collision model the world needs about {need} GB ({} B a grain, measured), more than the limit {limit} GB: at most {} grains",
                        limits::WORLD_BYTES_PER_GRAIN,
                        (limits::WORLD_BYTES_MAX / limits::WORLD_BYTES_PER_GRAIN).floor()
                    )
            }));
        }
    }
    let grain_seconds = n * scene.duration;
    if grain_seconds > limits::GRAIN_SECONDS_MAX {
        return Err(invalid("duration", scene.duration, &{
            let (work, bound) = super::apart(grain_seconds, limits::GRAIN_SECONDS_MAX);
            format!(
                    "grains.count × duration = {} × {} s = {work} grain·s exceeds the work bound {bound} grain·s (a run held in memory, as Python's saltation.run and the library's simulate_scene hold it, keeps about {:.1e} hop records at C-3's 2.3 hops/s); lower duration or grains.count",
                    scene.count,
                    num(scene.duration),
                    2.3 * grain_seconds
                )
        }));
    }
    if let IntegratorChoice::Rk4 { dt } | IntegratorChoice::Verlet { dt, .. } = scene.integrator {
        let per_grain = scene.duration / dt;
        let budget = crate::integrators::SolverOptions::default().max_steps as f64;
        if per_grain > budget {
            return Err(invalid("integrator.dt", dt, &{
                let (steps, budget) = super::apart(per_grain, budget);
                format!(
                        "duration / dt = {steps} steps per grain exceeds the solver's step budget {budget}; raise dt or lower duration"
                    )
            }));
        }
        let steps = grain_seconds / dt;
        if steps > limits::FIXED_STEPS_MAX {
            return Err(invalid("integrator.dt", dt, &{
                let (steps, bound) = super::apart(steps, limits::FIXED_STEPS_MAX);
                format!(
                        "grains.count × duration / dt = {steps} steps exceeds the work bound {bound} (minutes of work at ~0.3 µs a step); raise dt or lower duration or grains.count"
                    )
            }));
        }
    }
    if let Some(dt_out) = scene.trajectories_dt {
        let samples = grain_seconds / dt_out;
        if samples > limits::TRAJECTORY_SAMPLES_MAX {
            return Err(invalid("output.dt_out", dt_out, &{
                let (count, bound) = super::apart(samples, limits::TRAJECTORY_SAMPLES_MAX);
                format!(
                        "grains.count × duration / dt_out = {count} trajectory samples exceeds {bound} (about {:.0} GB of trajectories.csv); raise dt_out or lower duration or grains.count",
                        samples * limits::TRAJECTORY_BYTES_PER_SAMPLE / 1e9
                    )
            }));
        }
    }
    Ok(())
}

/// `x` rounded to six significant digits, for a bound in a message (`0.0042`, not the sum's
/// `0.004200000000000001`).
fn six_digits(x: f64) -> f64 {
    format!("{x:.5e}").parse().unwrap_or(x)
}
