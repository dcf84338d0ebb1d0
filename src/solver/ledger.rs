//! Where the emitted power is: the solver's ledger, and what one shot delivered to it.

use glam::DVec3;

use crate::scene::{PatchId, VertexId};

/// Where the emitted power is, per RGB channel (W). `emitted = unshot + absorbed + escaped`:
/// exactly, to round-off, in undirected mode, where every ray's energy lands somewhere. In
/// directed mode `escaped` is the power shot minus the power the form factors delivered: what
/// left an open scene plus the estimate's error, which can be negative. In a closed scene
/// nothing can leave, and a directed shot delivers all it sends: what its form factors failed
/// to deliver (or delivered too much) is spread over its receivers in proportion, and booked
/// in `redistributed`, outside the balance.
///
/// The sweeps that close an undirected pass ([`super::Shooter::Sweep`]) draw their rays by the
/// channels' sum and each ray carries its patch's colour, so a sweep sends each channel what it
/// took only on average: the difference is booked in `recoloured`, zero in sum, and
/// `emitted + recoloured = unshot + absorbed + escaped` channel by channel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PowerLedger {
    pub emitted: DVec3,
    pub unshot: DVec3,
    pub absorbed: DVec3,
    pub escaped: DVec3,
    pub redistributed: DVec3,
    pub recoloured: DVec3,
}

impl PowerLedger {
    /// The two ledgers' sums, field by field.
    pub(super) fn plus(self, other: PowerLedger) -> PowerLedger {
        PowerLedger {
            emitted: self.emitted + other.emitted,
            unshot: self.unshot + other.unshot,
            absorbed: self.absorbed + other.absorbed,
            escaped: self.escaped + other.escaped,
            redistributed: self.redistributed + other.redistributed,
            recoloured: self.recoloured + other.recoloured,
        }
    }

    /// Every field over `k`.
    pub(super) fn over(self, k: f64) -> PowerLedger {
        PowerLedger {
            emitted: self.emitted / k,
            unshot: self.unshot / k,
            absorbed: self.absorbed / k,
            escaped: self.escaped / k,
            redistributed: self.redistributed / k,
            recoloured: self.recoloured / k,
        }
    }

    /// `|emitted + recoloured - (unshot + absorbed + escaped)|` in the channel where it is
    /// largest, over the channels' mean emitted power (0 if none): channel by channel, so that
    /// power moved between channels and not booked shows.
    pub fn imbalance(&self) -> f64 {
        let total = self.emitted.element_sum();
        if total == 0.0 {
            return 0.0;
        }
        let off = self.emitted + self.recoloured - self.unshot - self.absorbed - self.escaped;
        off.abs().max_element() / (total / 3.0)
    }
}

/// The power each patch received in one shot, and in directed mode the irradiance each
/// vertex received; plus what was lost on the way.
#[derive(Default)]
pub(super) struct Received {
    /// Per patch, in patch order, each patch once: the incident power (W per channel) that
    /// counts for its unshot radiosity and the energy ledger, and the incident power that counts
    /// for its displayed radiosity. The two differ only under the paper's group weighting.
    pub(super) patches: Vec<(PatchId, DVec3, DVec3)>,
    /// Directed mode: incident irradiance (W/m²) per vertex.
    pub(super) vertices: Vec<(VertexId, DVec3)>,
    /// Power that hit the back of a one-sided patch: absorbed there.
    pub(super) back: DVec3,
    /// Power that left the scene, or in directed mode was not delivered.
    pub(super) escaped: DVec3,
    pub(super) rays: u64,
    /// Directed mode in a closed scene: the power the shot's quadrature failed to deliver,
    /// spread over the receivers (see [`Received::deliver_all`]).
    pub(super) redistributed: DVec3,
    /// Patches that received through a group, and the groups (or parts of them) acting as one:
    /// in undirected mode only of the groups a ray reached, the others are never judged.
    pub(super) grouped_patches: usize,
    pub(super) active_groups: usize,
}

impl Received {
    /// Makes a directed shot of `shot` (W per channel) in a closed scene deliver all of it:
    /// every receiver's power and every vertex's irradiance is scaled, channel by channel, by
    /// what was shot over what arrived. Returns the power so spread (what would have been
    /// booked as escaped). A channel of which nothing arrived, or where what arrived has the
    /// other sign (an overshot shot, negative, that delivered little), is left as it is.
    pub(super) fn deliver_all(&mut self, shot: DVec3) -> DVec3 {
        let delivered = shot - self.escaped;
        let arrived = (delivered * shot).cmpgt(DVec3::ZERO);
        let scale = DVec3::select(arrived, shot / delivered, DVec3::ONE);
        for (_, incident, displayed) in &mut self.patches {
            *incident *= scale;
            *displayed *= scale;
        }
        for (_, irradiance) in &mut self.vertices {
            *irradiance *= scale;
        }
        let spread = DVec3::select(arrived, self.escaped, DVec3::ZERO);
        self.escaped -= spread;
        spread
    }
}

/// Unshot power over emitted power of a ledger (0 when nothing is emitted).
pub(super) fn fraction(power: &PowerLedger) -> f64 {
    let emitted = power.emitted.element_sum();
    if emitted > 0.0 { power.unshot.element_sum() / emitted } else { 0.0 }
}
