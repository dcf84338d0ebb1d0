//! The live solve: a thread that owns a [`Solver`], takes commands on one channel and sends
//! what changed on another, bounded one.
//!
//! Every update carries the values that changed since the previous update that was *sent*,
//! so the UI applies each update it receives, in order, and is then exactly up to date. When
//! the UI falls behind, the channel is full and the worker simply goes on solving, folding the
//! next iterations into the next update that fits: at most [`QUEUE`] updates, each no larger
//! than the whole solution, ever wait, however fast the solver runs. The UI drains the channel
//! without blocking, and the worker never blocks on it either.
//!
//! Pause, reset and quit raise the solver's interrupt flag, so they take effect within one ray
//! batch even inside a long iteration.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_channel::{Receiver, Sender, TryRecvError, TrySendError};

use crate::scene::Scene;
use crate::solver::{Groups, Settings, SettingsError, Solution, Solver, StopReason};
use crate::trace::SceneBvh;

/// Updates that may wait in the channel.
pub const QUEUE: usize = 4;

/// What the UI asks of a worker.
#[derive(Clone, Debug)]
pub enum Command {
    /// New settings and groups: the solve starts again from the emitters.
    Configure {
        settings: Box<Settings>,
        groups: Box<Groups>,
    },
    /// Other groups for the shots to come, keeping the radiosities so far.
    SetGroups(Box<Groups>),
    Play,
    Pause,
    /// One iteration, then paused.
    Step,
    /// Back to the emitters, keeping the settings; paused.
    Reset,
    Quit,
}

/// One point of the convergence curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    pub iteration: u32,
    pub seconds: f64,
    pub rays: u64,
    /// Of the solution shown (with passes, of their mean once one has ended).
    pub unshot_fraction: f64,
    /// The pass of this iteration, from 1, and the estimated standard error of the passes'
    /// mean once two have ended.
    pub pass: u32,
    pub standard_error: Option<f64>,
    /// Whether the error is not estimated yet for want of every patch's second direct-light
    /// sample ([`Solver::error_awaits_samples`]).
    pub awaits_samples: bool,
}

/// What changed since the previous update.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Update {
    /// Every iteration since the previous update, oldest first (after a reset, from the first).
    pub progress: Vec<Progress>,
    /// The solve started again from the emitters before these iterations.
    pub restarted: bool,
    /// (patch, radiosity) for every patch whose radiosity changed.
    pub patch_radiosity: Vec<(u32, [f32; 3])>,
    /// (patch, unshot radiosity) for every patch whose unshot radiosity changed.
    pub patch_unshot: Vec<(u32, [f32; 3])>,
    /// (vertex, radiosity) for every vertex whose radiosity changed.
    pub vertex_radiosity: Vec<(u32, [f32; 3])>,
    pub state: RunState,
    /// A setting the worker refused, with why; it keeps the previous ones.
    pub error: Option<String>,
}

/// Whether the worker is solving.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RunState {
    #[default]
    Paused,
    Running,
    Converged,
    /// At the iteration or time cap of the settings, not converged.
    Capped,
}

/// The UI's side of a worker: send commands, drain updates, and on drop, quit and join.
pub struct Worker {
    commands: Sender<Command>,
    updates: Receiver<Update>,
    interrupt: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Worker {
    /// Starts a worker on `scene` with `settings` and `groups`, paused or running. `wake` is
    /// called after every update is sent (the viewer asks egui for a repaint there).
    pub fn spawn(
        scene: Arc<Scene>,
        bvh: Arc<SceneBvh>,
        settings: Settings,
        groups: Groups,
        running: bool,
        wake: impl Fn() + Send + 'static,
    ) -> Result<Worker, SettingsError> {
        let solver = Solver::with_groups(scene, bvh, settings, groups)?;
        let interrupt = solver.interrupt_flag();
        let (commands, inbox) = crossbeam_channel::unbounded();
        let (outbox, updates) = crossbeam_channel::bounded(QUEUE);
        // The solve's rays run on a pool that leaves one core to the UI and the software
        // rasteriser, so the window stays responsive however hard the solver works.
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(cores.saturating_sub(1).max(1))
            .thread_name(|i| format!("grouprad-rays-{i}"))
            .build()
            .expect("a thread pool can be built");
        let thread = std::thread::Builder::new()
            .name("grouprad-solver".into())
            .spawn(move || pool.install(|| Solve::new(solver, running, outbox, wake).serve(inbox)))
            .expect("a thread can be spawned");
        Ok(Worker { commands, updates, interrupt, thread: Some(thread) })
    }

    /// Sends a command. Those that make the shot in progress moot (pause, reset, configure,
    /// new groups, quit) first stop it; play and step queue behind it.
    pub fn send(&self, command: Command) {
        if !matches!(command, Command::Play | Command::Step) {
            self.interrupt.store(true, Ordering::Relaxed);
        }
        // The worker only goes away after Quit, which only `drop` sends.
        let _ = self.commands.send(command);
    }

    /// The oldest update waiting, if any, without blocking.
    pub fn try_next(&self) -> Option<Update> {
        self.updates.try_recv().ok()
    }

    /// Every update waiting, oldest first, without blocking.
    pub fn drain(&self) -> Vec<Update> {
        self.updates.try_iter().collect()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.send(Command::Quit);
        // Unblock a worker waiting to send (it never waits, but be sure) and join it.
        while self.updates.try_recv().is_ok() {}
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The worker's side: the solver and what the UI was last sent.
struct Solve<W> {
    solver: Solver,
    running: bool,
    outbox: Sender<Update>,
    wake: W,
    /// The values the UI has, as of the last update sent.
    sent: Solution,
    pending: Update,
}

impl<W: Fn()> Solve<W> {
    fn new(solver: Solver, running: bool, outbox: Sender<Update>, wake: W) -> Self {
        // The UI starts from zeros: the first update sends the emitters.
        let blank = Solution {
            patch_radiosity: vec![Default::default(); solver.scene().patches.len()],
            patch_unshot: vec![Default::default(); solver.scene().patches.len()],
            vertex_radiosity: vec![Default::default(); solver.scene().vertices.len()],
            ambient: Default::default(),
        };
        let pending = Update { restarted: true, ..Default::default() };
        Solve { solver, running, outbox, wake, sent: blank, pending }
    }

    fn serve(mut self, inbox: Receiver<Command>) {
        self.offer();
        loop {
            // Commands first; wait for one only while paused.
            let command = if self.running && self.can_go_on() {
                match inbox.try_recv() {
                    Ok(c) => Some(c),
                    Err(TryRecvError::Empty) => None,
                    Err(TryRecvError::Disconnected) => return,
                }
            } else if self.pending_is_empty() {
                match inbox.recv() {
                    Ok(c) => Some(c),
                    Err(_) => return,
                }
            } else {
                // Paused with an update the UI has no room for yet: poll for both.
                match inbox.recv_timeout(Duration::from_millis(10)) {
                    Ok(c) => Some(c),
                    Err(crossbeam_channel::RecvTimeoutError::Timeout) => None,
                    Err(crossbeam_channel::RecvTimeoutError::Disconnected) => return,
                }
            };
            if let Some(command) = command {
                self.solver.interrupt_flag().store(false, Ordering::Relaxed);
                match command {
                    Command::Quit => return,
                    Command::Play => self.running = true,
                    Command::Pause => self.running = false,
                    Command::Step => {
                        self.running = false;
                        self.iterate();
                    }
                    Command::Reset => {
                        self.running = false;
                        self.restart(self.solver.settings().clone(), self.solver.groups().clone());
                    }
                    Command::Configure { settings, groups } => self.restart(*settings, *groups),
                    Command::SetGroups(groups) => {
                        if let Err(e) = self.solver.set_groups(*groups) {
                            self.pending.error = Some(e.to_string());
                        }
                    }
                }
            } else if self.running && self.can_go_on() {
                self.iterate();
            }
            self.offer();
        }
    }

    fn restart(&mut self, settings: Settings, groups: Groups) {
        let scene = self.solver.scene().clone();
        let bvh = self.solver.bvh().clone();
        match Solver::with_groups(scene, bvh, settings, groups) {
            Ok(solver) => {
                // Keep the flag the UI holds.
                let flag = self.solver.interrupt_flag();
                self.solver = solver;
                self.solver.share_interrupt(flag);
                self.pending.progress.clear();
                self.pending.restarted = true;
            }
            Err(e) => self.pending.error = Some(e.to_string()),
        }
    }

    fn iterate(&mut self) {
        if let Some(report) = self.solver.step() {
            self.pending.progress.push(Progress {
                iteration: report.iteration,
                seconds: self.solver.seconds(),
                rays: self.solver.rays_traced(),
                unshot_fraction: self.solver.unshot_fraction(),
                pass: report.pass,
                standard_error: self.solver.standard_error(),
                awaits_samples: self.solver.error_awaits_samples(),
            });
        }
    }

    /// Neither converged nor at a cap: the solver's own stop rule.
    fn can_go_on(&self) -> bool {
        self.solver.stop_reason().is_none()
    }

    fn pending_is_empty(&self) -> bool {
        self.pending.progress.is_empty() && !self.pending.restarted && self.pending.error.is_none()
    }

    fn state(&self) -> RunState {
        match self.solver.stop_reason() {
            Some(StopReason::Converged) => RunState::Converged,
            Some(_) => RunState::Capped,
            None if self.running => RunState::Running,
            None => RunState::Paused,
        }
    }

    /// Sends what changed since the last update sent, if the channel has room.
    fn offer(&mut self) {
        if self.outbox.is_full() {
            return;
        }
        let now = Solution::of(&self.solver);
        let mut update = std::mem::take(&mut self.pending);
        update.patch_radiosity = changes(&self.sent.patch_radiosity, &now.patch_radiosity);
        update.patch_unshot = changes(&self.sent.patch_unshot, &now.patch_unshot);
        update.vertex_radiosity = changes(&self.sent.vertex_radiosity, &now.vertex_radiosity);
        update.state = self.state();
        match self.outbox.try_send(update) {
            Ok(()) => {
                self.sent = now;
                (self.wake)();
            }
            // Keep the news; the values are taken afresh next time.
            Err(TrySendError::Full(update) | TrySendError::Disconnected(update)) => {
                self.pending = Update {
                    progress: update.progress,
                    restarted: update.restarted,
                    error: update.error,
                    ..Default::default()
                };
            }
        }
    }
}

fn changes(before: &[glam::DVec3], now: &[glam::DVec3]) -> Vec<(u32, [f32; 3])> {
    before
        .iter()
        .zip(now)
        .enumerate()
        .filter(|(_, (a, b))| a != b)
        .map(|(i, (_, b))| (i as u32, b.as_vec3().to_array()))
        .collect()
}
