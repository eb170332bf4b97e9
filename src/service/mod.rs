//! `rigmap run`: the appliance's service.
//!
//! # Boot
//!
//! Logging first (so a config error is logged), then the config (`--config`, else
//! `$RIGMAP_CONFIG`, else `/etc/rigmap/rigmap.toml`, else the built-in default), the armature,
//! the mapping (pinned pairs win), the plan, the source, the outputs, the control socket. Any
//! error there ends the boot with the message that names what is wrong.
//!
//! # The frame loop
//!
//! Waits on the source for the next event, at most until the next idle tick (`idle_hz`) and
//! never more than 5 ms, so that signals and the control socket are read promptly: a frame is
//! retargeted; user and device events go to the safety layer ([`safety`]) and the
//! outputs. On a frame, or at an idle tick when none came, the safety layer decides the intent
//! and every output gets the pose. It never waits on an output. Every tick also reads the
//! signals and the control socket, pings the systemd watchdog ([`notify`]), and updates the
//! status. A source that fails is reopened with backoff (0.5 s doubling to 10 s) while the
//! outputs carry on: holding, then easing to neutral.
//!
//! # Reload (SIGHUP)
//!
//! A worker thread reads, validates and (where needed) maps the new config while the frame
//! loop runs on with the old one ([`Reloader`]). Any error, or a panic in the loader, is logged
//! and the running configuration stays. Otherwise, between two frames: the mapping is computed again only if
//! the skeleton, armature or mapping settings changed (else, if only `[retarget]` changed, just
//! the plan); the source is reopened only if `[source]` changed (taken back if the new one
//! will not open); each output is kept if its settings are unchanged (an OSC output also needs
//! the same mapping, a servo output the same armature). A changed servo output hands its pulses
//! to its replacement, which starts from them rather than from neutral.
//!
//! # Stop (SIGTERM, SIGINT)
//!
//! `STOPPING=1`; the servos ease to neutral, for at most `[safety] stop_ms` (at once under
//! e-stop); then each output's `at_exit` (pulses off, by default); exit 0.

pub mod control;
pub mod notify;
pub mod status;
pub mod web;

use std::fmt::Write as _;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::backoff::Backoff;
use crate::config::{Config, ConfigError, ConfigFrom, Overrides, ServiceSettings};
use crate::output::vmc::Humanoid;
use crate::output::{self, AnyOutput, Output, OutputError, OutputFrame, OutputSettings};
use crate::pipeline::Pipeline;
use crate::report;
use crate::retarget::{Plan, Retargeter};
use crate::safety::{Phase, Safety};
use crate::skeleton::frame::SkeletonFrame;
use crate::source::{self, Event, Indicator, Source, SourceError, SourceSettings};
use control::{Access, Command, Control};
use notify::Notifier;

/// The signals the service obeys, as flags the frame loop reads.
#[derive(Debug, Clone, Default)]
pub struct Signals {
    pub stop: Arc<AtomicBool>,
    pub reload: Arc<AtomicBool>,
    pub estop: Arc<AtomicBool>,
    pub release: Arc<AtomicBool>,
}

impl Signals {
    /// SIGTERM and SIGINT stop, SIGHUP reloads, SIGUSR1 engages the e-stop, SIGUSR2 releases it.
    pub fn register() -> std::io::Result<Signals> {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM, SIGUSR1, SIGUSR2};
        let s = Signals::default();
        signal_hook::flag::register(SIGTERM, s.stop.clone())?;
        signal_hook::flag::register(SIGINT, s.stop.clone())?;
        signal_hook::flag::register(SIGHUP, s.reload.clone())?;
        signal_hook::flag::register(SIGUSR1, s.estop.clone())?;
        signal_hook::flag::register(SIGUSR2, s.release.clone())?;
        Ok(s)
    }
}

/// The source, reopened with backoff when it fails.
struct SourceSlot {
    settings: SourceSettings,
    source: Option<Box<dyn Source>>,
    name: String,
    /// 0.5 s doubling to 10 s.
    backoff: Backoff,
    /// A replay without loop that came to its end: not reopened.
    finished: bool,
    /// Counts openings, so that a reopened device is told the state again (its LED).
    generation: u64,
}

impl SourceSlot {
    fn open(settings: SourceSettings) -> Result<SourceSlot, SourceError> {
        let source = source::open(&settings)?;
        Ok(SourceSlot {
            name: source.name(),
            settings,
            source: Some(source),
            backoff: Backoff::new(
                Duration::from_millis(500),
                Duration::from_secs(10),
                Instant::now(),
            ),
            finished: false,
            generation: 1,
        })
    }

    fn fail(&mut self, now: Instant) {
        self.source = None;
        self.backoff.failed(now);
    }

    fn retry(&mut self, now: Instant) {
        if self.source.is_some() || self.finished || !self.backoff.due(now) {
            return;
        }
        match source::open(&self.settings) {
            Ok(s) => {
                report::info(format_args!("source: {} open again", s.name()));
                self.name = s.name();
                self.source = Some(s);
                self.backoff.succeeded();
                self.generation += 1;
            }
            Err(e) => {
                report::warn(format_args!(
                    "source: {e}; trying again in {:.1} s",
                    self.backoff.delay().as_secs_f64()
                ));
                self.fail(now);
            }
        }
    }
}

/// Everything a configuration makes.
struct Running {
    config: Config,
    pipeline: Pipeline,
    source: SourceSlot,
    outputs: Vec<AnyOutput>,
    control: Option<Control>,
    /// The live view (`[service] http`), and which config its page's statics are of.
    web: Option<web::Web>,
    generation: u64,
}

fn open_web(s: &ServiceSettings) -> Result<Option<web::Web>, ServiceError> {
    s.http
        .map(|addr| {
            web::Web::start(addr, s.http_token.clone(), s.secret.clone(), s.auth_window)
                .map_err(ServiceError::Web)
        })
        .transpose()
}

fn access(s: &ServiceSettings) -> Access {
    Access {
        allow: s.allow.clone(),
        secret: s.secret.clone(),
        window: s.auth_window,
    }
}

/// Why the service could not start, or a reload could not take.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Source(#[from] SourceError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Web(#[from] web::WebError),
    #[error("service.control {addr}: cannot listen: {source}")]
    Control {
        addr: std::net::SocketAddr,
        source: std::io::Error,
    },
    /// A reload's loader or scorer panicked, or its worker vanished.
    #[error("the new config crashed its loader: {0}")]
    Crashed(crate::guard::Panic),
    #[error("its worker stopped without an answer")]
    WorkerGone,
}

fn open_control(s: &ServiceSettings) -> Result<Option<Control>, ServiceError> {
    s.control
        .map(|addr| {
            Control::bind(addr, access(s)).map_err(|source| ServiceError::Control { addr, source })
        })
        .transpose()
}

impl Running {
    fn boot(config: Config) -> Result<Running, ServiceError> {
        let pipeline = Pipeline::new(&config);
        let mapped = pipeline.mapping.pairs.len();
        report::info(format_args!(
            "{} → {} ({} bones, {mapped} driven, {} mode)",
            config.profile,
            config.armature.name,
            config.armature.bones.len(),
            config.retarget.mode.name()
        ));
        let source = SourceSlot::open(config.source.clone())?;
        report::info(format_args!("source: {}", source.name));
        let outputs = output::open(&config.outputs, &config.armature, &pipeline.driven)?;
        if outputs.is_empty() {
            report::warn(format_args!(
                "no outputs configured: poses go nowhere ([[output.osc]], [[output.servo]])"
            ));
        }
        for o in &outputs {
            report::info(format_args!("output: {}", o.name()));
        }
        let control = open_control(&config.service)?;
        if let Some(c) = &control {
            report::info(format_args!(
                "control: e-stop on {}",
                c.local_addr().map(|a| a.to_string()).unwrap_or_default()
            ));
        }
        let web = open_web(&config.service)?;
        if let Some(w) = &web {
            let (statics, svg) = web::statics(&config, &pipeline, 0);
            w.set_statics(statics, svg);
        }
        Ok(Running {
            config,
            pipeline,
            source,
            outputs,
            control,
            web,
            generation: 0,
        })
    }

    /// Applies a new, valid config whose mapping [`prepare`] computed off the frame loop (see
    /// the module's Reload section). What can fail (opening OSC outputs, binding a new control
    /// address, opening a changed source) is done first; on a failure the running
    /// configuration is left as it was.
    fn reload(&mut self, prepared: Prepared) -> Result<(), ServiceError> {
        let Prepared {
            config: new,
            pipeline,
        } = prepared;
        let old = &self.config;
        let remap = pipeline.is_some();
        let replan = new.retarget != old.retarget || new.bone_options != old.bone_options;
        let driven = pipeline
            .as_ref()
            .map_or(&self.pipeline.driven, |p| &p.driven);
        // An OSC output's bones follow the mapping; a servo output's follow the armature.
        let keep: Vec<bool> = new
            .outputs
            .iter()
            .enumerate()
            .map(|(k, s)| {
                old.outputs.get(k) == Some(s)
                    && match s {
                        OutputSettings::Osc(_) => !remap,
                        OutputSettings::Vmc(v) => match v.humanoid {
                            Humanoid::Embedded => true,
                            Humanoid::Armature(_) => new.armature == old.armature,
                        },
                        OutputSettings::Servo(_) | OutputSettings::Dmx(_) => {
                            new.armature == old.armature
                        }
                    }
            })
            .collect();
        let mut opened_osc: Vec<Option<AnyOutput>> = Vec::new();
        for (s, keep) in new.outputs.iter().zip(&keep) {
            opened_osc.push(match s {
                OutputSettings::Osc(o) if !keep => Some(AnyOutput::Osc(Box::new(
                    crate::output::osc::OscOutput::open(o, &new.armature, driven)?,
                ))),
                OutputSettings::Vmc(v) if !keep => Some(AnyOutput::Vmc(Box::new(
                    crate::output::vmc::VmcOutput::open(v, &new.armature)?,
                ))),
                _ => None,
            });
        }
        let control = if new.service.control != old.service.control {
            Some(open_control(&new.service)?)
        } else {
            None
        };
        let web_changed = new.service.http != old.service.http
            || new.service.http_token != old.service.http_token;
        let old_service = web_changed.then(|| old.service.clone());
        if new.source != old.source {
            // The old source may hold what the new one needs (a port, the device): let it go,
            // and take it back if the new one will not open.
            self.source.source = None;
            match SourceSlot::open(new.source.clone()) {
                Ok(s) => {
                    report::info(format_args!("reload: source {}", s.name));
                    let generation = self.source.generation;
                    self.source = s;
                    self.source.generation = generation + 1;
                }
                Err(e) => {
                    self.source.backoff.now(Instant::now());
                    self.source.retry(Instant::now());
                    return Err(e.into());
                }
            }
        }
        // Everything that could fail has opened: the new configuration takes over.
        if let Some(p) = pipeline {
            report::info(format_args!(
                "reload: mapped again ({} bones driven)",
                p.mapping.pairs.len()
            ));
            self.pipeline = p;
        } else if replan {
            report::info(format_args!("reload: new retargeting settings"));
            self.pipeline.retargeter = Retargeter::new(Plan::new(
                &new.armature,
                &self.pipeline.mapping,
                &new.retarget,
                &new.bone_options,
            ));
        }
        let mut old_outputs: Vec<Option<AnyOutput>> = std::mem::take(&mut self.outputs)
            .into_iter()
            .map(Some)
            .collect();
        for (k, (s, osc)) in new.outputs.iter().zip(opened_osc).enumerate() {
            if keep[k] {
                self.outputs
                    .push(old_outputs[k].take().expect("kept output"));
                continue;
            }
            // A servo output lets go of its port first (the new one opens the same port) and
            // hands on its pulses, so the new one starts where the servos are, not at neutral.
            // Only between outputs of the same kind: a servo's pulses are not a DMX
            // channel's values.
            let resume = match old_outputs.get_mut(k).and_then(Option::take) {
                Some(mut gone) => {
                    let same = matches!(
                        (&gone, s),
                        (AnyOutput::Servo(_), OutputSettings::Servo(_))
                            | (AnyOutput::Dmx(_), OutputSettings::Dmx(_))
                    );
                    let pulses = if same {
                        gone.channel_pulses()
                    } else {
                        Vec::new()
                    };
                    gone.close();
                    pulses
                }
                None => Vec::new(),
            };
            let o = match (s, osc) {
                (_, Some(o)) => o,
                (OutputSettings::Servo(servo), None) => {
                    let resume: Vec<(u8, _)> = resume
                        .iter()
                        .filter_map(|&(c, p)| Some((u8::try_from(c).ok()?, p)))
                        .collect();
                    match crate::output::servo::ServoOutput::open_resuming(servo, &resume) {
                        Ok(o) => AnyOutput::Servo(o),
                        Err(e) => {
                            report::error(format_args!("reload: {e}"));
                            continue;
                        }
                    }
                }
                (OutputSettings::Dmx(dmx), None) => {
                    match crate::output::dmx::DmxOutput::open_resuming(dmx, &resume) {
                        Ok(o) => AnyOutput::Dmx(Box::new(o)),
                        Err(e) => {
                            report::error(format_args!("reload: {e}"));
                            continue;
                        }
                    }
                }
                (OutputSettings::Osc(_) | OutputSettings::Vmc(_), None) => {
                    unreachable!("opened above")
                }
            };
            report::info(format_args!("reload: output {}", o.name()));
            self.outputs.push(o);
        }
        for mut gone in old_outputs.into_iter().flatten() {
            report::info(format_args!("reload: output {} removed", gone.name()));
            gone.close();
        }
        if let Some(old_service) = old_service {
            // The old server lets go of its port first; a new one that will not start leaves
            // the old one running again (the rest of the reload stands).
            self.web = None;
            match open_web(&new.service) {
                Ok(w) => self.web = w,
                Err(e) => {
                    report::error(format_args!("reload: {e}; the live view stays as it was"));
                    self.web = open_web(&old_service).ok().flatten();
                }
            }
        }
        if let Some(w) = &self.web {
            w.set_access(new.service.secret.clone(), new.service.auth_window);
        }
        self.generation += 1;
        if let Some(w) = &self.web {
            let (statics, svg) = web::statics(&new, &self.pipeline, self.generation);
            w.set_statics(statics, svg);
        }
        match control {
            Some(c) => self.control = c,
            None => {
                if let Some(c) = self.control.as_mut() {
                    c.set_access(access(&new.service));
                }
            }
        }
        self.config = new;
        Ok(())
    }
}

/// How often the frame loop looks at signals and the control socket when no frame comes.
const CONTROL_EVERY: Duration = Duration::from_millis(5);

/// Where an e-stop came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Origin {
    /// A signal (SIGUSR1, SIGUSR2): someone at the box.
    Local,
    /// The control socket.
    Network,
}

/// Who engaged the e-stop, so that a stop engaged at the box is not released from the network.
#[derive(Debug, Default)]
struct Estop {
    by: Option<Origin>,
    /// When a refused release was last logged (at most every 10 s: a flood is not a log).
    refused_at: Option<Instant>,
}

impl Estop {
    fn engage(&mut self, origin: Origin, safety: &mut Safety) {
        // A local stop stays local even when the network asks again.
        if self.by != Some(Origin::Local) {
            self.by = Some(origin);
        }
        if !safety.estopped() {
            safety.set_estop(true);
            report::warn(format_args!(
                "e-stop ({}): motion stopped until released",
                match origin {
                    Origin::Local => "signal",
                    Origin::Network => "control message",
                }
            ));
        }
    }

    fn refuse(&mut self) {
        if self
            .refused_at
            .is_none_or(|t| t.elapsed() >= Duration::from_secs(10))
        {
            self.refused_at = Some(Instant::now());
            report::warn(format_args!(
                "control: an unauthenticated release was refused (sign it with [service] secret, or send SIGUSR2)"
            ));
        }
    }

    fn release(&mut self, origin: Origin, safety: &mut Safety) {
        if !safety.estopped() {
            return;
        }
        if self.by == Some(Origin::Local) && origin == Origin::Network {
            report::warn(format_args!(
                "control: the e-stop was engaged at the box and is released only there (SIGUSR2)"
            ));
            return;
        }
        self.by = None;
        safety.set_estop(false);
        report::info(format_args!("e-stop released"));
    }
}

/// A new configuration, read, validated and mapped, ready to be swapped in.
struct Prepared {
    config: Config,
    /// The new mapping, when the skeleton, armature or mapping settings changed.
    pipeline: Option<Pipeline>,
}

/// Reads, validates and maps the config for a reload: everything slow (a 40,000-bone glTF, the
/// scorer) and everything that could panic happens here, on a worker thread.
fn prepare(
    from: &ConfigFrom,
    overrides: &Overrides,
    old: &Config,
) -> Result<Prepared, ServiceError> {
    let new = from.load(overrides)?;
    let remap = new.profile != old.profile
        || new.armature != old.armature
        || new.mapping != old.mapping
        || new.choices != old.choices;
    let pipeline = remap.then(|| Pipeline::new(&new));
    Ok(Prepared {
        config: new,
        pipeline,
    })
}

/// The reload in progress, if any: a worker thread preparing the new configuration while the
/// frame loop goes on with the old one. A SIGHUP during a reload asks for another once it is
/// done (the file may have changed again).
#[derive(Default)]
struct Reloader {
    pending: Option<(
        std::sync::mpsc::Receiver<Result<Prepared, ServiceError>>,
        Instant,
    )>,
    again: bool,
}

impl Reloader {
    fn start(&mut self, from: &ConfigFrom, overrides: &Overrides, old: &Config) {
        if self.pending.is_some() {
            self.again = true;
            return;
        }
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        let (from, overrides, old) = (from.clone(), overrides.clone(), old.clone());
        let spawned = std::thread::Builder::new()
            .name("rigmap-reload".into())
            .spawn(move || {
                // A panic in a loader or the scorer fails this reload, never the service.
                let result = crate::guard::catch("reload", || prepare(&from, &overrides, &old))
                    .unwrap_or_else(|panic| Err(ServiceError::Crashed(panic)));
                let _ = tx.send(result);
            });
        match spawned {
            Ok(_) => self.pending = Some((rx, Instant::now())),
            Err(e) => report::error(format_args!(
                "reload: cannot start its worker: {e}; still running the configuration loaded before"
            )),
        }
    }

    /// The prepared configuration once the worker is done, with the time it took. Never blocks.
    fn poll(&mut self) -> Option<(Result<Prepared, ServiceError>, Duration)> {
        let (rx, started) = self.pending.as_ref()?;
        let result = match rx.try_recv() {
            Ok(r) => r,
            Err(std::sync::mpsc::TryRecvError::Empty) => return None,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => Err(ServiceError::WorkerGone),
        };
        let took = started.elapsed();
        self.pending = None;
        Some((result, took))
    }
}

/// The running service: what a configuration made ([`Running`]), and the state the frame loop
/// keeps between turns. Each turn takes the signals and control messages, reads the source,
/// sends the outputs, and shows the state.
struct Daemon {
    r: Running,
    notifier: Notifier,
    safety: Safety,
    status: status::Status,
    /// The status line, built in place (no allocation per turn).
    status_buf: String,
    /// The last frame retargeted.
    frame: Option<SkeletonFrame>,
    user: Option<u32>,
    /// systemd has been told the service is ready.
    ready: bool,
    stopping: bool,
    last_send: Instant,
    /// The next idle send, when no frame comes.
    next_tick: Instant,
    next_watchdog: Instant,
    next_systemd_status: Instant,
    next_osc_status: Instant,
    /// The phase last logged.
    phase: Phase,
    /// What the source's LED was last told, and for which opening of the source.
    indicated: Option<(u64, Indicator)>,
    reloader: Reloader,
    estop: Estop,
}

impl Daemon {
    fn boot(config: Config) -> Result<Daemon, ServiceError> {
        let r = Running::boot(config)?;
        let safety = Safety::new(r.config.safety.clone(), Instant::now());
        let now = Instant::now();
        Ok(Daemon {
            notifier: Notifier::from_env(),
            status: status::Status::new(r.config.service.status_every),
            status_buf: String::with_capacity(512),
            frame: None,
            user: None,
            ready: false,
            stopping: false,
            last_send: now,
            next_tick: now,
            next_watchdog: now,
            next_systemd_status: now,
            next_osc_status: now,
            phase: safety.phase(),
            indicated: None,
            reloader: Reloader::default(),
            estop: Estop::default(),
            safety,
            r,
        })
    }

    /// Signals (stop, reload, e-stop, release), a reload that is ready, and control messages.
    fn take_signals(
        &mut self,
        now: Instant,
        from: &ConfigFrom,
        overrides: &Overrides,
        signals: &Signals,
    ) {
        if signals.stop.swap(false, Ordering::Relaxed) && !self.stopping {
            self.stopping = true;
            self.notifier.stopping();
            report::info(format_args!(
                "stopping: easing to neutral (at most {:.1} s)",
                self.safety.settings.stop_within.as_secs_f64()
            ));
            self.safety.stop(now);
        }
        if signals.reload.swap(false, Ordering::Relaxed) && !self.stopping {
            self.notifier.reloading();
            self.reloader.start(from, overrides, &self.r.config);
        }
        // Once stopping, a reload still being prepared is left unapplied: the stop sequence
        // runs on the configuration it started with.
        if let Some((prepared, took)) = self.reloader.poll().filter(|_| !self.stopping) {
            // Swapped in between two frames: the loop never waited for the worker.
            match prepared.and_then(|p| self.r.reload(p)) {
                Ok(()) => {
                    self.safety.settings = self.r.config.safety.clone();
                    self.status.every = self.r.config.service.status_every;
                    report::info(format_args!(
                        "reload: {} applied (prepared in {:.0} ms)",
                        from.describe(),
                        took.as_secs_f64() * 1000.0
                    ));
                }
                Err(e) => report::error(format_args!(
                    "reload: {e}; still running the configuration loaded before"
                )),
            }
            if std::mem::take(&mut self.reloader.again) && !self.stopping {
                self.reloader.start(from, overrides, &self.r.config);
            } else {
                self.notifier.ready();
            }
        }
        // The e-stop: engaged by anyone allowed; released locally, or over the network with
        // the secret and only if it was engaged over the network.
        if signals.estop.swap(false, Ordering::Relaxed) {
            self.estop.engage(Origin::Local, &mut self.safety);
        }
        if signals.release.swap(false, Ordering::Relaxed) {
            self.estop.release(Origin::Local, &mut self.safety);
        }
        if let Some(w) = &self.r.web {
            let (estop, safety) = (&mut self.estop, &mut self.safety);
            w.requests(&mut |r| match r {
                web::WebRequest::Estop => estop.engage(Origin::Network, safety),
                web::WebRequest::Release {
                    authenticated: true,
                } => estop.release(Origin::Network, safety),
                web::WebRequest::Release {
                    authenticated: false,
                } => estop.refuse(),
            });
        }
        if let Some(c) = self.r.control.as_mut() {
            while let Some(req) = c.poll() {
                match (req.command, req.authenticated) {
                    (Command::Estop, _) => self.estop.engage(Origin::Network, &mut self.safety),
                    (Command::Release, true) => {
                        self.estop.release(Origin::Network, &mut self.safety)
                    }
                    (Command::Release, false) => self.estop.refuse(),
                }
            }
        }
    }

    /// The source's next event, waiting at most until the next idle send (and never long:
    /// an e-stop must not wait on the source). Whether a frame was retargeted, and when the
    /// event came.
    fn read_source(&mut self, now: Instant) -> (bool, Instant) {
        self.r.source.retry(now);
        // Never wait long on the source: signals and the control socket are read once per
        // turn, and an e-stop must cut the pulses within milliseconds, not a frame later.
        let wait = self
            .next_tick
            .saturating_duration_since(now)
            .min(CONTROL_EVERY);
        let mut fresh = false;
        let event = match self.r.source.source.as_mut() {
            Some(s) => s.next(wait),
            None => {
                std::thread::sleep(wait.min(Duration::from_millis(50)));
                Ok(None)
            }
        };
        let received = Instant::now();
        match event {
            Ok(Some(Event::Frame(f))) => {
                if crate::guard::catch("retargeting", || self.r.pipeline.retargeter.step(&f))
                    .is_ok()
                {
                    if f.joints.iter().any(|j| j.confidence > 0.0) {
                        self.safety.frame(received);
                    }
                    self.frame = Some(f);
                    fresh = true;
                } else {
                    // A bug on this frame: drop it, start the retargeter afresh from its plan,
                    // and treat the performer as lost (hold, then ease to neutral) until frames
                    // retarget again.
                    self.safety.lost(received);
                    self.r.pipeline.retargeter = Retargeter::new(Plan::new(
                        &self.r.config.armature,
                        &self.r.pipeline.mapping,
                        &self.r.config.retarget,
                        &self.r.config.bone_options,
                    ));
                }
            }
            Ok(Some(e @ (Event::UserFound(_) | Event::UserLost(_)))) => {
                match e {
                    Event::UserFound(u) => {
                        self.user = Some(u);
                        report::info(format_args!("user {u} found"));
                    }
                    Event::UserLost(u) => {
                        self.user = None;
                        self.safety.lost(received);
                        report::info(format_args!("user {u} lost"));
                    }
                    _ => {}
                }
                for o in &mut self.r.outputs {
                    o.event(&e);
                }
            }
            Ok(Some(e @ (Event::UserOutOfView(_) | Event::UserInView(_)))) => {
                // Frames stop while out of view: the safety holds, then eases, as for any
                // silence; the log says why.
                match e {
                    Event::UserOutOfView(u) => report::info(format_args!("user {u} out of view")),
                    Event::UserInView(u) => report::info(format_args!("user {u} in view again")),
                    _ => {}
                }
                for o in &mut self.r.outputs {
                    o.event(&e);
                }
            }
            Ok(Some(Event::DeviceLost(why))) => {
                report::warn(format_args!("source: {why}; reopening"));
                self.safety.lost(received);
                self.user = None;
                self.r.source.fail(received);
            }
            Ok(None) => {}
            Err(SourceError::Finished { .. }) => {
                report::info(format_args!(
                    "source: {} came to its end",
                    self.r.source.name
                ));
                self.safety.lost(received);
                self.r.source.source = None;
                self.r.source.finished = true;
            }
            Err(e) => {
                report::warn(format_args!("source: {e}; reopening"));
                self.safety.lost(received);
                self.r.source.fail(received);
            }
        }
        (fresh, received)
    }

    /// The outputs: on a fresh frame, or at the idle tick. Returns the time it sent at.
    fn send_outputs(&mut self, fresh: bool, received: Instant) -> Instant {
        let now = Instant::now();
        if fresh || now >= self.next_tick {
            let (intent, pulses_off) = self.safety.tick(now);
            let dt_s = now.duration_since(self.last_send).as_secs_f64();
            self.last_send = now;
            let out = OutputFrame {
                pose: self.r.pipeline.retargeter.pose(),
                human: if fresh { self.frame.as_ref() } else { None },
                dt_s,
                intent,
                pulses_off,
            };
            // An output that hits a bug is closed (its `at_exit`: pulses off by default) and
            // dropped; the others go on.
            let mut broken = None;
            for (k, o) in self.r.outputs.iter_mut().enumerate() {
                if crate::guard::catch("output", || o.send(&out)).is_err() {
                    broken = Some(k);
                }
            }
            if let Some(k) = broken {
                let mut gone = self.r.outputs.remove(k);
                report::error(format_args!(
                    "output {} stopped after a bug; closed as its at_exit says",
                    gone.name()
                ));
                let _ = crate::guard::catch("output", || gone.finish());
            }
            self.next_tick = now + Duration::from_secs_f64(1.0 / self.r.config.service.idle_hz);
            if fresh {
                self.status.frame(Instant::now().duration_since(received));
            }
            if !self.ready {
                self.ready = true;
                self.notifier.ready();
                report::info(format_args!("running"));
            }
        }
        now
    }

    /// The stop has eased every output to neutral, or run out of time.
    fn stopped(&self, now: Instant) -> bool {
        self.stopping
            && self
                .safety
                .stop_done(now, self.r.outputs.iter().all(|o| o.settled()))
    }

    /// The state, for people and for systemd: the phase, the LED, the watchdog, the status
    /// line and `/rigmap/status`.
    fn show_state(&mut self, now: Instant) {
        if self.safety.phase() != self.phase {
            self.phase = self.safety.phase();
            if self.phase != Phase::Stopping {
                report::info(format_args!("{}", self.phase.name()));
            }
        }
        if self.r.config.service.led {
            let want = match (self.r.source.source.is_some(), self.phase) {
                (false, _) => Indicator::Error,
                (true, Phase::Following) => Indicator::Tracking,
                (true, _) => Indicator::Searching,
            };
            if self.indicated != Some((self.r.source.generation, want)) {
                self.indicated = Some((self.r.source.generation, want));
                if let Some(s) = self.r.source.source.as_mut() {
                    s.indicate(want);
                }
            }
        }
        if let Some(every) = self.notifier.watchdog_every()
            && now >= self.next_watchdog
        {
            self.notifier.watchdog();
            self.next_watchdog = now + every;
        }
        let fps = self.status.fps(now);
        if self.notifier.enabled() && now >= self.next_systemd_status {
            self.next_systemd_status = now + Duration::from_secs(1);
            self.notifier.status(format_args!(
                "{} | {} | {} | {fps:.1} fps{}",
                self.r.source.name,
                self.user.map_or(0, |u| u),
                self.phase.name(),
                if self.safety.estopped() {
                    " | E-STOP"
                } else {
                    ""
                }
            ));
        }
        if self.r.config.service.status_osc && now >= self.next_osc_status {
            self.next_osc_status = now + Duration::from_secs(1);
            for o in &mut self.r.outputs {
                o.service_status(
                    if self.safety.estopped() {
                        "estop"
                    } else {
                        self.phase.name()
                    },
                    self.user,
                    fps,
                );
            }
        }
        if self.status.due(now) {
            self.status_buf.clear();
            let _ = match self.user {
                Some(u) => write!(self.status_buf, "{} | user {u}", self.r.source.name),
                None => write!(self.status_buf, "{} | no user", self.r.source.name),
            };
            let _ = write!(
                self.status_buf,
                " | {}{} | {fps:.1} fps | {:.2} ms",
                self.phase.name(),
                if self.safety.estopped() {
                    " E-STOP"
                } else {
                    ""
                },
                self.status.latency_ms()
            );
            for o in &self.r.outputs {
                self.status_buf.push_str(" | ");
                o.status(&mut self.status_buf);
            }
            self.status.show(&self.status_buf, now);
        }
        self.publish_web(now, fps);
    }

    /// The live view's state, a few times a second: written into the view's own buffer and
    /// handed over without waiting (see [`web`]).
    fn publish_web(&mut self, now: Instant, fps: f64) {
        use web::{json_num, json_str};
        let Some(w) = self.r.web.as_mut() else {
            return;
        };
        if let Some(source) = self.r.source.source.as_ref() {
            w.update_depth(now, |v| source.depth_view(v));
        }
        if !w.due(now) {
            return;
        }
        let has_depth = w.has_depth;
        let mut b = std::mem::take(&mut w.buf);
        b.push_str("{\"config\":");
        let _ = write!(b, "{}", self.r.generation);
        b.push_str(",\"source\":");
        json_str(&mut b, &self.r.source.name);
        b.push_str(",\"source_state\":");
        json_str(
            &mut b,
            match (&self.r.source.source, self.r.source.finished) {
                (Some(_), _) => "open",
                (None, true) => "finished",
                (None, false) => "reopening",
            },
        );
        b.push_str(",\"phase\":");
        json_str(&mut b, self.phase.name());
        let _ = write!(
            b,
            ",\"estop\":{},\"depth\":{has_depth}",
            self.safety.estopped()
        );
        match self.user {
            Some(u) => {
                let _ = write!(b, ",\"user\":{u}");
            }
            None => b.push_str(",\"user\":null"),
        }
        b.push_str(",\"fps\":");
        json_num(&mut b, fps);
        b.push_str(",\"joints\":");
        match &self.frame {
            Some(f) => {
                b.push('[');
                for (k, j) in f.joints.iter().enumerate() {
                    if k > 0 {
                        b.push(',');
                    }
                    b.push('[');
                    for v in [j.position.x, j.position.y, j.position.z] {
                        json_num(&mut b, v);
                        b.push(',');
                    }
                    json_num(&mut b, f64::from(j.confidence));
                    b.push(']');
                }
                b.push(']');
                b.push_str(",\"profile\":");
                json_str(&mut b, f.profile.name());
            }
            None => b.push_str("null"),
        }
        b.push_str(",\"bones\":[");
        for (k, p) in self.r.pipeline.retargeter.pose().bones.iter().enumerate() {
            if k > 0 {
                b.push(',');
            }
            b.push('[');
            for v in [p.head.x, p.head.y, p.head.z, p.tail.x, p.tail.y, p.tail.z] {
                json_num(&mut b, v);
                b.push(',');
            }
            let _ = write!(b, "{}]", u8::from(p.driven));
        }
        b.push_str("],\"outputs\":[");
        for (k, o) in self.r.outputs.iter().enumerate() {
            if k > 0 {
                b.push(',');
            }
            self.status_buf.clear();
            o.status(&mut self.status_buf);
            b.push_str("{\"status\":");
            json_str(&mut b, &self.status_buf);
            b.push_str(",\"channels\":[");
            let mut first = true;
            o.channels(&mut |c| {
                if !std::mem::take(&mut first) {
                    b.push(',');
                }
                let _ = write!(b, "{{\"ch\":{},\"bone\":", c.number);
                json_str(&mut b, c.bone);
                b.push_str(",\"axis\":");
                json_str(&mut b, c.axis);
                b.push_str(",\"angle\":");
                json_num(&mut b, c.angle_deg.unwrap_or(f64::NAN));
                b.push_str(",\"value\":");
                json_num(&mut b, c.value);
                b.push_str(",\"min\":");
                json_num(&mut b, c.min);
                b.push_str(",\"max\":");
                json_num(&mut b, c.max);
                b.push_str(",\"unit\":");
                json_str(&mut b, c.unit);
                let _ = write!(
                    b,
                    ",\"at_limit\":{},\"slewing\":{}}}",
                    c.at_limit, c.slewing
                );
            });
            b.push_str("]}");
        }
        b.push_str("]}");
        let w = self.r.web.as_mut().expect("checked above");
        w.buf = b;
        w.publish();
    }

    fn finish(mut self) {
        self.status.clear();
        for o in &mut self.r.outputs {
            o.finish();
        }
        report::info(format_args!("stopped"));
    }
}

/// Runs until stopped. Returns an error only at boot.
pub fn run(
    from: &ConfigFrom,
    overrides: &Overrides,
    signals: &Signals,
) -> Result<(), ServiceError> {
    report::info(format_args!(
        "rigmap {} starting with {}",
        env!("CARGO_PKG_VERSION"),
        from.describe()
    ));
    let mut d = Daemon::boot(from.load(overrides)?)?;
    loop {
        let now = Instant::now();
        d.take_signals(now, from, overrides, signals);
        let (fresh, received) = d.read_source(now);
        let now = d.send_outputs(fresh, received);
        if d.stopped(now) {
            break;
        }
        d.show_state(now);
    }
    d.finish();
    Ok(())
}
