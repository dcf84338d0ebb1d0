//! One iteration of the solver in its parts, which [`Solver::step`] calls in order: choosing
//! the shooter, spending what it holds, the shot of each mode, and receiving what arrives. A
//! kind of shooter is added here; a shooting mode has its branch in [`Solver::shoot`] beside
//! its per-shot type.

use glam::DVec3;

use super::grouping::plan::{ReceivePlan, Source};
use super::grouping::shooting::TRACE_PARTIAL_SHARE;
use super::queue::ShooterQueue;
use super::{EmissionShot, Mode, Received, Shooter, Solver, directed, undirected};
use crate::rng::Rng;
use crate::scene::PatchId;

/// A shot in the making: who shoots, and what each shooting patch spends.
pub(super) struct Shot {
    pub shooter: Shooter,
    /// The patches whose unshot radiosity the shot takes: a group's members, or the patch.
    pub members: Vec<PatchId>,
    /// Each member's unshot radiosity before the shot, given back if it is abandoned.
    held: Vec<(PatchId, DVec3)>,
    /// The members that shoot, with the radiosity each spends: what it held and what it was
    /// promised.
    spent: Vec<(PatchId, DVec3)>,
    /// Undirected mode: each shooting member's share of the rays.
    shares: Vec<undirected::RayShare>,
    rays: u32,
    /// A sweep: what its rays send less what its members held, per channel (see
    /// [`super::PowerLedger`]).
    recoloured: DVec3,
}

/// The key of the random stream a sweep's rays are drawn from, apart from those of its
/// emitters and batches.
const SWEEP_STREAM: u64 = 1 << 62;

impl Solver {
    /// The patch or group with the most unshot power (ties go to the lower patch id, and a
    /// patch before a group), or a sweep where one closes the pass, and what the ambient term
    /// promises each patch per unit reflectance. In directed mode the members of a group that
    /// does not shoot as one rank alone. `None` when nothing is left to shoot.
    pub(super) fn select(&mut self) -> Option<(Shooter, DVec3)> {
        if self.sweeping() {
            return Some((Shooter::Sweep, DVec3::ZERO));
        }
        // Overshooting, a shooter shoots what it holds and what the ambient term says it will
        // still receive (Feda and Purgathofer 92): it is then that far ahead, its unshot
        // negative, until the light it was promised arrives. Shooters rank by what they would
        // shoot now, which the ambient term changes with every shot.
        let mut promise = DVec3::ZERO;
        if self.overshooting() {
            promise = self.ambient_of_pass();
            let owed: Vec<DVec3> = (self.patch_unshot.iter().zip(&self.scene.patches))
                .map(|(u, patch)| *u + patch.reflectance.as_dvec3() * promise)
                .collect();
            self.queue = ShooterQueue::new(&self.scene, &self.groups, &self.shooting_whole, &owed);
        }
        let shooter = self.queue.strongest()?;
        Some((shooter, promise))
    }

    /// Takes the shooter's unshot radiosity, and what it was `promised`, for the shot. In
    /// undirected mode the rays are shared among the members by power; in a group, a member
    /// whose share rounds to no ray keeps its unshot radiosity for a later shot: spending it
    /// with no ray to carry it would lose it. A sweep spends all, its rays drawn so that each
    /// member sends what it held on average (see [`undirected::sweep_rays`]).
    pub(super) fn spend(&mut self, shooter: Shooter, promise: DVec3) -> Shot {
        let members: Vec<PatchId> = match shooter {
            Shooter::Patch(p) => vec![p],
            Shooter::Group(g) => self.groups.group(g).patches.clone(),
            Shooter::Sweep => self.scene.patch_ids().filter(|p| self.patch_unshot[p.index()] != DVec3::ZERO).collect(),
        };
        let held: Vec<(PatchId, DVec3)> = members.iter().map(|&p| (p, self.patch_unshot[p.index()])).collect();
        let mut spent: Vec<(PatchId, DVec3)> = Vec::with_capacity(members.len());
        for &(p, unshot) in &held {
            let promised = self.scene.patch(p).reflectance.as_dvec3() * promise;
            self.patch_unshot[p.index()] = DVec3::ZERO - promised;
            if unshot + promised != DVec3::ZERO {
                spent.push((p, unshot + promised));
            }
        }
        let mut shot = Shot {
            shooter,
            members,
            held,
            spent,
            shares: Vec::new(),
            rays: self.settings.rays_per_shot,
            recoloured: DVec3::ZERO,
        };
        if self.settings.mode == Mode::Undirected {
            let powers: Vec<(PatchId, DVec3)> =
                shot.spent.iter().map(|&(p, u)| (p, u * self.scene.patch(p).area as f64)).collect();
            let power: f64 = powers.iter().map(|(_, p)| p.element_sum()).sum();
            shot.rays = self.settings.rays_for(power, self.power.emitted.element_sum());
            if shooter == Shooter::Sweep {
                let offset = Rng::for_stream(self.settings.seed, &[self.iteration as u64, SWEEP_STREAM]).next_f64();
                shot.shares = undirected::sweep_rays(&powers, shot.rays, offset);
                let sent: DVec3 = shot.shares.iter().map(|s| s.power).sum();
                shot.recoloured = sent - powers.iter().map(|(_, p)| *p).sum::<DVec3>();
                return shot;
            }
            shot.shares = undirected::share_rays(&powers, shot.rays);
            let mut shooting = shot.shares.iter().map(|e| e.patch).peekable();
            shot.spent.retain(|&(p, unshot)| {
                let shoots = shooting.next_if_eq(&p).is_some();
                if !shoots {
                    self.patch_unshot[p.index()] = unshot;
                }
                shoots
            });
        }
        shot
    }

    /// The power the shot sends, per channel.
    pub(super) fn shot_power(&self, shot: &Shot) -> DVec3 {
        shot.spent.iter().map(|&(p, u)| u * self.scene.patch(p).area as f64).sum()
    }

    /// Where the shot comes from, as the grouping rules see it.
    fn source(&self, shot: &Shot) -> Source {
        let (rays, share) = (shot.rays, self.share_of_unshot(shot));
        match shot.shooter {
            Shooter::Patch(p) => {
                let patch = self.scene.patch(p);
                Source { center: patch.centroid, normal: Some(patch.normal), rays, share, group: None }
            }
            Shooter::Group(g) => {
                Source { center: self.groups.shape(g).center, normal: None, rays, share, group: Some(g) }
            }
            Shooter::Sweep => unreachable!("a sweep's receivers receive alone: it has no source to judge groups by"),
        }
    }

    /// The share of the power still to shoot that the shot carries, at most 1 (overshot, the
    /// unshot power can be less than the shot's).
    fn share_of_unshot(&self, shot: &Shot) -> f64 {
        let power = self.shot_power(shot).element_sum().abs();
        let unshot = self.power.unshot.element_sum().max(power);
        if unshot > 0.0 { power / unshot } else { 0.0 }
    }

    /// Makes the shot in the solver's mode; changes nothing but the undirected accumulator.
    pub(super) fn shoot(&mut self, shot: &Shot) -> Received {
        match self.settings.mode {
            Mode::Undirected => self.shoot_undirected(shot),
            Mode::Directed => self.shoot_directed(shot),
        }
    }

    fn shoot_undirected(&mut self, shot: &Shot) -> Received {
        // A sweep's rays come from everywhere, and carry so little that no group's hits would
        // reach a threshold: each receiver receives alone.
        let source = (!self.groups.is_empty() && shot.shooter != Shooter::Sweep).then(|| self.source(shot));
        let receiving = match &source {
            None => undirected::Receiving::Alone,
            Some(source) => {
                undirected::Receiving::Grouped { groups: &self.groups, settings: &self.settings.grouping, source }
            }
        };
        let rays = undirected::Rays {
            scene: &self.scene,
            bvh: &self.bvh,
            emitters: &shot.shares,
            seed: self.settings.seed,
            iteration: self.iteration,
            interrupt: &self.interrupt,
        };
        rays.shoot(receiving, &mut self.accumulator)
    }

    fn shoot_directed(&self, shot: &Shot) -> Received {
        let shot_power = self.shot_power(shot);
        let source = self.source(shot);
        let grouped_plan;
        let plan = if self.groups.is_empty() {
            &self.ungrouped
        } else {
            grouped_plan = ReceivePlan::new(&self.scene, &self.groups, &self.settings.grouping, &source, false);
            &grouped_plan
        };
        let light = directed::Light {
            scene: &self.scene,
            bvh: &self.bvh,
            topology: &self.topology,
            groups: directed::GroupReceiving {
                plan,
                rays: self.settings.grouping.group_rays,
                seed: self.settings.seed,
                iteration: self.iteration,
                interrupt: &self.interrupt,
                trace_partial: source.share >= TRACE_PARTIAL_SHARE,
            },
        };
        let received = match shot.shooter {
            Shooter::Patch(p) => {
                let unshot = shot.spent.first().map_or(DVec3::ZERO, |&(_, u)| u);
                // The shot that carries an emitter's emission carries the direct light; its
                // later shots reflect what it received, like any patch's.
                let emission = self.scene.patch(p).emission.as_dvec3();
                let emitting = emission != DVec3::ZERO && unshot.element_sum() >= emission.element_sum();
                light.patch(p, unshot, self.settings.delta_area_side(emitting))
            }
            Shooter::Group(g) => {
                let shape = self.groups.shape(g);
                let near = shape.radius * self.settings.grouping.dissolve_radii.max(1.0);
                light.group(&shot.spent, shape.center, near, self.settings.grouping.group_sources)
            }
            Shooter::Sweep => unreachable!("directed passes end at eps: only rays by power sweep"),
        };
        let mut received =
            Received { grouped_patches: plan.grouped_patches, active_groups: plan.active.len(), ..received };
        if self.closed {
            received.redistributed = received.deliver_all(shot_power);
        }
        received
    }

    /// Where the shot carries an emitter's emission and the emitter shoots alone, the share
    /// of each channel of what it sends that is its emission, which every receiver then books
    /// as direct light too; and it marks the emitters whose emission the shot carries.
    fn emission_share(&mut self, shot: &Shot) -> Option<DVec3> {
        let mut share = None;
        for &(p, sent) in &shot.spent {
            let emission = self.scene.patch(p).emission.as_dvec3();
            if emission == DVec3::ZERO || self.emission_shots[p.index()] != EmissionShot::Held {
                continue;
            }
            if shot.shooter == Shooter::Patch(p) {
                self.emission_shots[p.index()] = EmissionShot::Alone;
                // Until its first shot an emitter holds its emission and what it received.
                share = Some(DVec3::select(sent.cmpgt(DVec3::ZERO), emission / sent, DVec3::ZERO));
            } else {
                self.emission_shots[p.index()] = EmissionShot::Mixed;
            }
        }
        share
    }

    /// Gives the shooters back what they held: the shot was abandoned part-way.
    pub(super) fn give_back(&mut self, shot: &Shot) {
        for &(p, unshot) in &shot.held {
            self.patch_unshot[p.index()] = unshot;
        }
    }

    /// Books what the receivers got: each reflects its share of it, to shoot later, and
    /// absorbs the rest. Returns the patches whose radiosity changed, in id order.
    pub(super) fn receive(&mut self, shot: &Shot, received: &Received) -> Vec<PatchId> {
        // The ledger keeps the unshot power by the shots' own books: what was shot leaves it,
        // what was reflected joins it.
        let mut unshot_total = self.power.unshot - self.shot_power(shot);
        let mut absorbed = received.back;
        let mut changed = Vec::with_capacity(received.patches.len());
        let emission_share = self.emission_share(shot);
        for &(p, incident, displayed) in &received.patches {
            let patch = self.scene.patch(p);
            let rho = patch.reflectance.as_dvec3();
            let area = patch.area as f64;
            let reflected = rho * incident;
            self.patch_unshot[p.index()] += reflected / area;
            self.patch_radiosity[p.index()] += rho * displayed / area;
            if let Some(share) = emission_share {
                self.patch_direct[p.index()] += share * rho * displayed / area;
            }
            unshot_total += reflected;
            absorbed += incident - reflected;
            changed.push(p);
        }
        let touched = shot.members.iter().copied().chain(received.patches.iter().map(|&(p, _, _)| p));
        self.queue.update(&self.scene, &self.groups, &self.patch_unshot, touched);
        for &(v, irradiance) in &received.vertices {
            self.vertex_radiosity[v.index()] += self.topology.vertex_reflectance[v.index()] * irradiance;
        }
        // Overshot, the unshot power can be negative; otherwise only by round-off.
        self.power.unshot = if self.overshooting() { unshot_total } else { unshot_total.max(DVec3::ZERO) };
        self.power.absorbed += absorbed;
        self.power.escaped += received.escaped;
        self.power.redistributed += received.redistributed;
        self.power.recoloured += shot.recoloured;
        changed
    }
}
