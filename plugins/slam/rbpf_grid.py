"""Plugin ``rbpf_grid``: grid-based Rao-Blackwellized particle-filter SLAM (ALGORITHMS §1).

Two proposals (``proposal``). ``refined``, the default and what most of this docstring
describes: one scan match on the best particle's map moves every particle, which is then
refined on that same map and weighed by the map correlation ρ (eq 3-5). ``improved`` (issue
14, after GMapping's improved proposal; section "The improved proposal" below): every
particle is fitted to its OWN map, drawn from the fit's Gaussian and weighed by a tempered
per-beam likelihood. Both resample (low-variance) when N_eff < N/2, and both expose
:class:`FilterDiagnostics` (``diagnostics``: the particles' spread, N_eff and resamplings per
update; bench/bench_slam.py prints them beside the ATE).

What it is: each particle carries a pose and its own log-odds occupancy grid (0.1 m cells by
default, growing with the explored area) in a copy-on-write tile pool shared by all
particles (:mod:`tiles`), so descendants of one ancestor share memory until they write. One
filter update, when the robot has travelled ``update_distance`` or turned ``update_angle``
since the last one and a scan is at hand:

1. **scan matching** (once, not per particle): the newest LMS200 scan is matched against the
   best particle's map from the best pose moved by the odometry (:mod:`scanmatch`); the
   matched motion replaces the odometry motion for this update (kept if the match fails).
   The odometry prediction is first corrected by a learnt systematic turn per metre
   (``turn_bias_gain``: a wheel-radius error, estimated from good matches), and the matcher
   is weakly pulled towards the prediction (``match_prior_xy``/``_theta``) so directions
   the scan leaves unconstrained (along a featureless street, across a carriageway) follow
   the odometry;
2. **sampling**: every particle moves by that motion through Thrun's odometry motion model
   with α1..α4 (:mod:`motion`). The α are the noise of the *scan-matched* motion, far
   smaller than the raw odometry's (measured: proposal noise that the weights of eq 3-5
   cannot tell apart at 0.1 m cells random-walks the map); then, beyond the paper, every
   sampled pose takes ``particle_refine`` Gauss-Newton steps on the likelihood field the
   match was made on (the best map's; one field, so this costs point look-ups, not a
   matching per particle), each pulled towards its own sample. Without it only the best
   particle is ever corrected: the others random-walk by the α noise against their own
   maps (measured spread after 550 updates: 0.45 m, 1.6°), the weights of eq 3-5 barely
   tell them apart, and every switch of the best particle brings its drift into the
   estimate. The weights stay w·ρ (the proposal/motion-model ratio of eq 2 is taken as 1).
   Measured with the coarse settings (below) on a recording of the default course made on
   2026-12-13 at 12:23: mean ATE 0.42 m without the refinement (0.17-0.62 m, filter seeds
   0-4), 0.155 m with it (0.151-0.160 m, seeds 0-9).
3. **weighting**: the map correlation ρ of eq 3-5 between the local map of the scan at the
   particle's pose (its returns and the free cells just before them) and the particle's map
   over their overlap (:mod:`mapping`); ρ is clipped below at ``rho_floor``; since the
   proposal is the motion model, eq 2 reduces to w_t = w_t-1 · p(z|m,x) with
   p(z|m,x) = ρ^``sharpness`` (default 1: the paper's p ∝ ρ, no tempering); a particle
   whose overlap is too small keeps its weight;
4. **map integration** with free-space ray tracing into every particle's grid;
5. **adaptive resampling** (low-variance, with the plugin's generator) when
   N_eff = 1/Σw² < ``resample_ratio`` · N.

Between updates the pose is dead-reckoned from odometry. While the robot stands still
(odometry speeds under ``still_speed``) a scan is integrated every ``refresh_period`` seconds
into every particle's map at its pose, with no matching, weighting or resampling, so that the
map keeps up with what moves (a pedestrian's legs, seen while walking past, are cleared by
the beams that later pass where they were). An odometry step that the
reported velocities cannot explain (a wheel slip: more than ``jump_distance`` /
``jump_angle`` beyond v·dt, ω·dt) makes the next scan match ignore the odometry prediction
and search its wide window. The output is the best particle (largest weight before
resampling): its pose, and its grid as probabilities with the observed mask. The grid
object is updated in place on every filter update (``PoseEstimate.updated`` says when; its
``stamp`` is that update's time); it is a
:class:`~ace_bt_plugins.traversability.counting_grid.TrackedGrid` whose ``revision`` and
``changes_since`` give the box of the tiles each update re-rendered, so ace_max fuses only
there (measured on the recorded course, odometry_only's grid, 3000 steps: fusion 0.35 ms a
step instead of 14 ms diffing the whole raster). Scans with fewer than ``min_returns``
returns (a burst of max-range readings) are not integrated; the update waits for a good
one. ``timings`` holds the seconds each part of the last update took (diagnostics only).

Measured on the recorded default course (bench/bench_slam.py's recording, 346 m, driven by
experiments/baseline.yaml on the true pose; ATE over filter seeds 0-9): the defaults give
0.113 m (0.113-0.141, mean 0.133), which meets issue 4's 0.15 m; the defaults before
2026-12-14 (experiments/slam.yaml's ``rbpf-grid-coarse``: 0.5 m updates, turn-bias gain 0.05,
heading pull 0.05 rad, the override on, unseen returns not weighed, no heading margin) give
0.324 m (0.156-0.334, mean 0.266). The parts of the difference: updates every 0.3 m (the
along-track part fell from 0.107 to 0.081 m RMS: features correct it more often), the firmer
heading pull (the scan's heading is set by the cells to about 0.2° an update, the odometry's
change over 0.3 m straight is good to about 0.5°; 0.005 rad diverged, 1.9 m), the override off
(every override seen on five recorded streams, 13 in all, slid the pose along a facade),
``weigh_unseen_returns`` (with 0.3 m updates the weights otherwise turned the best particle
towards the facades: 1.2° in 150 s, narrow world seed 1) and ``heading_margin`` (below).
What is left is the odometry along featureless facades (the scan cannot see motion along a
plain wall; driving the true heading with the odometry's distances gives 0.127 m), slow
heading drift on streets first driven (after a corner the last street's along-track error is
the new street's cross-track offset), and the 0.1 m cells: the matched pose snaps to put walls
on cell centres (shifting the start by 2.5 / 5 / 7.5 cm moved the first street's cross-track
offset from +4.5 cm to +2.1 / +0.1 / -2.2 cm).

One recording is one path. Replayed on the 36 closed-loop streams of
experiments/course_check.yaml (bench/bench_slam_streams.py; streams recorded at 5e5ae4f by the
coarse settings, whose replays reproduce the live ATE), the defaults give a mean ATE of 0.154 m
(median 0.149, max 0.245, none over 0.3 m), the coarse settings 0.195 (median 0.167, max 0.595;
4 over 0.3 m), and the defaults without ``heading_margin`` 0.287 (median 0.147, max 1.70; 6
over 0.3 m). Live, each setting driving its own paths through the 36 course checks, the
defaults reach the goal in 36 (with dynamic_window's creep, 34 without: both others stalled
beside a facade at the narrow world's poles, ATE 0.15 and 0.17 m), none collides, mean ATE
0.175 m (median 0.146, max 0.466; 4 over 0.3 m); the coarse settings 35 (one stuck at 0.52 m),
none collides, 0.195 (median 0.167, max 0.595; 4 over 0.3 m). Replayed on the 36 streams the
defaults drove there (their replays reproduce the live ATE to 1 mm), the coarse settings give
0.204 (median 0.174, max 0.982; 4 over 0.3 m): the defaults win on either set of paths.
Judge a change on all three. (Those "reach the goal" counts were the robot's belief, within
0.5 m of its estimate. Judged on the truth, goal_distance_m <= 1 m, bench/bench_unseen.py at
cf729d8 gave the defaults' vis-vor third 9 of 9 on munich_mini seeds 1-6 and narrow 1-3, no
collision; the 20 held-out generated cities of seeds 100000-100019 gave 10 of 20, 41 curb
contacts in 13 runs, median slam_ate_m 0.279 m, max 1.685: the shipped worlds flatter.)
Updates come about 1.6 times as often as at 0.5 m: 2.6 ms per 20 Hz step on the recorded course
against 1.7 (30 particles); one update 12.6 ms with 30 particles, 33.4 with 100.

Why ``heading_margin``: with the firm heading pull, three of those streams diverged (1.5-1.7 m).
On munich_mini diffusion seed 2 the true heading stayed constant while the odometry's turned
+1.65° over one 0.3 m update (SPEC's α2 δtrans is about 0.15° per 20 Hz step, so 0.5° an
update: a 3σ excursion); the pulled fit kept +1.12° of it (score 0.894) where the scan alone
found -0.19° (0.946), and every street after was mapped turned. The override would have taken
it but also frees the position; the heading margin refits with the heading pull released and
takes that fit when it scores 0.03 better (scanmatch).

Tried and not kept (ATE on the recorded course unless said): updates every 0.3 m with the coarse
pulls (0.132 m, but live 3 of 22 runs collided or ended over 0.7 m); turn-bias gains 0.01-0.07
per metre; the weighted mean pose instead of the best particle's (one seed of three 1.18 m); the
likelihood field as blurred occupancy (bilinear interpolation still peaks at cell centres:
0.6 m); a higher field threshold (log-odds 2: 0.63 m); 0.4 m and 0.8 m updates (0.158, 0.336
with the coarse pulls); a weaker or stronger position pull (match_prior_xy 0.05: 0.219; 0.01:
0.301); 100 particles (0.153); sigma 0.08 (0.154); returns to 30 m (1.87); dropping the
correction along directions the scan's surface normals leave unconstrained (degeneracy
remapping after Zhang et al. 2016): no gain over the pull; a distance-residual scan matcher
(0.16 m here, but double the mean over the 36 streams); learning the odometry's distance scale
like its turn (windows of 20-100 m: no stable estimate, as chaotic as without, and even the true
+0.25% fixed made one live stream 1.85 m). Without the particle refinement (the paper's
proposal): 0.368 m with the defaults, 0.42 m with the coarse settings (0.17-0.62 m by seed).

The improved proposal (``proposal: improved``). Measured with the refined proposal on the
synthetic block (issue 14): the particles' spread had a median of 1.2 mm and 0.004°, N_eff a
median of 29.95 of 30, no resampling in 384 updates: every particle takes the best particle's
match refined on the best particle's map, and ρ is too flat to select (0.9 against 0.8 is a
factor of 1.125). With ``improved`` an update (:mod:`proposal`):

1. the best particle's scan match (as above) gives every particle its initial guess, its pose
   moved by the matched motion (the Gauss-Newton basin of a 0.1 m field is narrow);
2. every particle is fitted to its own map by Fisher scoring, vectorised over particles x
   returns (80 returns, a 7 x 7-cell patch of the particle's own grid around each, read once
   per update), with the motion as a Gaussian prior: its mean the matched motion
   (``prior_on_match``; False: the particle's own odometry, its distance scaled by the
   particle's wheel-scale hypothesis ``odom_scale_sd``), its covariance the odometry's over
   the update (``odom_var_xy`` along, ``odom_var_theta``);
3. the particle is drawn from N(x*, (I + Q⁻¹)⁻¹), I the information of its returns (each
   f·a aᵀ/σ_p², a the Jacobian of its distance along the field's gradient): wide along a
   plain facade (the odometry's spread), narrow across it; standard deviations floored at
   2 mm / 0.03°, capped at 5 cm / 0.6°, scaled by ``proposal_spread``;
4. the weight factor is η^(1/T), log η ≈ L(x*) - ½ Δᵀ Q⁻¹ Δ - ½ log det(I + Q⁻¹) (Laplace),
   L the per-beam likelihood-field log-likelihood Σ log(ε + (1-ε) f), T =
   ``proposal_temperature`` (the returns of a wall share its error; without tempering the
   weights resample on the jitter of the draws).

Chosen: a tempered per-beam likelihood rather than a tempered ρ (ρ is a correlation over the
scan's band: between particles centimetres apart it moves in the third decimal; a per-beam
log-likelihood moves by a nat per return a decimetre off). Measured, filter seed 0 (numbers
change with every seed; these are single draws): on the recorded default course
(bench/bench_slam.py's recording made on 2026-12-21 at f3c8acd: its ground-truth stages make
it independent of this plugin; 966 updates, the filter's generator the runner's) the refined
defaults give 0.135 m (N_eff median 29.4, least 28.9, no resampling in 966 updates);
improved with T 5 and the full spread 0.355 m (prior on the odometry: 1.06 m; with a 0.03 m
σ_p: 0.47 m), T 20 and spread 0.3 (the improved defaults) 0.176 m, and without draws or
weights (every particle its own fit, no resampling) 0.133 m, all with 30 particles: on this
course the draws' jitter costs more than the diversity buys. More particles did not buy
accuracy there either: improved with 100 particles 0.288 m (N_eff median 78, least 33, 63
resamplings; one draw), with 200 0.258 m (N_eff median 149, least 59, 50 resamplings), the
refined proposal with 100 0.153 m (measured on an older recording, above). On three 150 m
loops of slam_world.plain_block (drive seed 0, tests/test_slam_loops.py): refined ATE 0.124
m, loop ends 0.082 / 0.070 / 0.070 m, no resampling; improved defaults 0.203 m, 0.154 /
0.190 / 0.187 m, N_eff median 21 (least 13), 26 resamplings in 1329 updates, spread median
14 mm and 0.05°. The loops' error is the first loop's map: along a plain facade the scan
cannot see the along-track drift (0.1-0.15 m by a street's end), a corner turns it into the
next street's cross-track offset, and a revisit follows that map. The weights did not yet
pick the right lineage: at the resamplings the kept particles' mean error was that of the
dropped ones (0.191 against 0.188 m; T 60, the prior on the odometry at 1e-4 m²/m: 0.176
against 0.204, 72% of resamplings, but ATE 0.217 m: the best particle of a wide cloud is a
noisy estimate). Per-particle wheel-scale hypotheses (``odom_scale_sd``) did not help either
(block 0.204 m, T 5, prior on the odometry). So ``improved`` stays selectable, not the
default.

Timing (bench/bench_slam.py's first table, measured on 2026-12-21 with the machine's 2 cores
at a load of 10, so about 5 times the unloaded figures; the ratios hold): one update with 30
particles 68.7 ms refined, 131.9 improved (the per-particle fit and draw 59.9 ms, against
1.7 for the refinement and 0.3 for ρ); improved 100 particles 367 ms, 200 particles 695 ms.
Scaled to the refined 12.6 ms unloaded, improved costs about 24 ms at 30 particles (over the
15 ms budget), 67 at 100 and 128 at 200; the fit is (P, 80 returns, 49 cells) arrays four
times an update, so fewer returns or a 5 x 5 patch would buy most of that back (not measured
for accuracy).

Revisits (``revisits``, issue 14 item 2; off by default, :mod:`revisit`). With it the tile
store keeps a per-cell stamp (the distance travelled when each cell was first observed, copied
on write with its tile, so every lineage has its own). When the robot comes within 3 m of where
it was 50 m of travel or more ago (the filter's own trail), the scan is matched against the OLD
part of the best particle's map only (cells first observed up to 5 m past that earliest pass),
over a window of 3 standard deviations of a drift covariance grown by odometry noise since the
last such fit (long along a plain facade, narrow across); cells the old part never observed
count as on a wall and beams that pass through an old wall disagree, so an old map's edge does
not pull the scan along a facade. The fit's information (the negative Hessian of its per-beam
log-likelihood, tempered) is fused with the local match in information form behind a
Mahalanobis gate, the particles are refined on the old field, and every particle's
log-likelihood on its OWN old map joins its weight, so that lineages whose first-pass map
disagrees with the revisited part lose weight and are dropped at the next resampling
(tests/test_slam_revisits.py). ``match_wide_margin`` (off by default) makes the wide search's
fit beat the local one by a score margin before it wins.

Measured on three loops of one block of generated plain-facade cities
(bench/bench_slam_loops.py; figures in its module docstring): the error where a loop ends is
set by the first loop — along a plain street only corners correct the odometry's distance
scale, and a revisit can only bring the pose back to the first loop's map — so revisits alone
hardly move the loop ends; a bad wide match at a corner (a 0.3 m jump on city 1) is what
``match_wide_margin`` 0.1 removes. Cost: about twice the update time on revisit updates.

What it is not: a loop-closure back end (no graph optimisation: a map distorted on the first
loop stays so; revisits correct the pose against it, not the map). It never reads the world:
only odometry and scans.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ace_bt import StagePlugin, hookimpl
from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import LaserScan, Odometry, PoseEstimate
from ace_bt.stages import StageContext

from .mapping import MapModel, integrate, map_correlation, place, scan_samples
from .motion import Trigger, as_pose, sample_motion
from .proposal import ProposalParams, improved_proposal, odometry_precision
from .revisit import Drift, RevisitParams, Trail, match_old, old_log_likelihood
from .scanmatch import MatchParams, match, refine_poses
from .tiles import TileStore

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RbpfGridParams:
    """Parameters of ``rbpf_grid``.

    ``sharpness`` is the one tempering knob: the likelihood is ρ^sharpness (1, the default, is
    the paper's p ∝ ρ). Sharper weights (8, 20) resampled more often without lowering the
    error on the synthetic block or the recorded default course (bench/bench_slam.py).
    """

    particles: int = 30  # number of particles (the paper used 200)
    resolution: float = 0.1  # grid cell edge (m)
    alpha1: float = 0.001  # rot noise from rotation (of the scan-matched motion)
    alpha2: float = 0.0005  # rot noise from translation (rad/m)
    alpha3: float = 0.001  # trans noise from translation
    alpha4: float = 0.0005  # trans noise from rotation (m/rad)
    update_distance: float = 0.3  # travel that triggers an update (m); features correct the
    # along-track drift more often than at 0.5 m (recorded course: 0.107 -> 0.081 m RMS)
    update_angle: float = 0.3  # turn that triggers an update (rad)
    min_returns: int = 20  # scans with fewer returns are not integrated
    refresh_period: float = 0.5  # standing still, integrate a scan this often (s; 0: off)
    still_speed: float = 0.05  # below this speed (m/s and rad/s) the robot stands still
    turn_bias_gain: float = 0.03  # learning rate of the odometry's turn per metre (0: off;
    # per update, so 0.05 at 0.5 m updates is about this at 0.3 m)
    turn_bias_max: float = 0.05  # clamp of that estimate (rad/m)
    jump_distance: float = 0.1  # an odometry step this much beyond v·dt is a jump (m)
    jump_angle: float = 0.05  # the same for ω·dt (rad)
    fault_margin: float | None = None  # score gain by which a fit without the pull towards
    # the odometry overrules it (an unnoticed wheel slip); None, the default: never (every
    # override measured on five recorded streams, 13 in all, slid the pose along a plain
    # facade; the slip the issue injects is reported by the odometry's jump, see jump_distance)
    fault_after: int = 5  # the matcher may overrule the odometry (an unnoticed slip) only
    # from this update on: a map of the first scans, whose far returns along a facade lie
    # metres apart, scores a slide along it better by aliasing (narrow world, seed 1: the
    # first update overruled a correct 0.52 m of odometry with 0.24 m, for good)
    rho_floor: float = 0.01  # negative/small correlations are clipped to this
    sharpness: float = 1.0  # likelihood = rho ** sharpness (1: the paper's p ∝ ρ)
    min_overlap: int = 30  # cells of overlap needed to weight a particle
    weigh_unseen_returns: bool = True  # eq 3-5 also over returns in cells the particle's
    # map has not observed, at the prior 0.5 (see mapping.map_correlation); off, with 0.3 m
    # updates the weights turned the best particle towards the facades (1.2° in 150 s,
    # narrow world seed 1; one recorded-course seed of ten 0.46 m)
    resample_ratio: float = 0.5  # resample when N_eff < ratio * N
    l_occ: float = 0.85  # log-odds of a return
    l_free: float = -0.4  # log-odds of a beam passing
    l_clamp: float = 4.0  # log-odds clamp (±)
    max_range_free: float = 10.0  # free space along max-range beams (m)
    particle_refine: int = 3  # Gauss-Newton steps of every sampled particle on the matched
    # field (0: off)
    scan_matching: bool = True  # correct the odometry by scan matching once per update
    match_range: float = 20.0  # returns used for matching (m)
    match_sigma: float = 0.1  # likelihood-field width (m); measured: 0.08 lowered the ATE on
    # the recorded full course (filter seeds 0-9: mean 0.45 -> 0.33 m) but raised it on the
    # first 90 m of tests/test_slam_course.py (0.136 -> 0.229 m); 0.05 and 0.15 worse on both
    match_accept: float = 0.5  # below this score the wide search runs
    match_min_score: float = 0.3  # below this the match is rejected
    match_window_xy: float = 0.7  # wide search half-width (m)
    match_window_theta: float = 0.26  # wide search half-angle (rad)
    match_wide_margin: float = 0.0  # the wide search's fit wins only by this score margin
    match_prior_xy: float = 0.02  # pull of the matcher towards the odometry (m; larger: weaker)
    match_prior_theta: float = 0.01  # the same for heading (rad): the scan's heading is set by
    # the cells to about 0.2° an update, the odometry's over 0.3 m straight to about 0.5°
    # (0.005 diverged, 1.9 m); heading_margin releases it when the odometry turned
    proposal: str = "refined"  # "refined": every particle moved by the best map's match and
    # refined on that map, weighed by ρ (eq 3-5); "improved": every particle fitted to its own
    # map and drawn from the fit's Gaussian, weighed by the per-beam likelihood (proposal.py)
    proposal_temperature: float = 20.0  # improved: the summed per-beam log-likelihood / this
    proposal_spread: float = 0.3  # improved: scale of the proposal's standard deviations
    proposal_points: int = 80  # improved: returns per particle
    proposal_iterations: int = 3  # improved: Fisher-scoring steps per particle
    proposal_sigma: float = 0.1  # improved: likelihood-field width (m)
    proposal_point_sigma: float = 0.1  # improved: a return's standard deviation in the fit's
    # information matrix (m)
    odom_var_xy: float = 2e-4  # improved: odometry variance along the motion (m² per m)
    odom_var_theta: float = 2e-4  # improved: odometry heading variance (rad² per m)
    prior_on_match: bool = True  # improved: the prior's mean is the particle moved by the best
    # map's matched motion (False: by its own scaled odometry)
    odom_scale_sd: float = 0.005  # improved: spread of the particles' odometry distance scales
    # at the start (a wheel-radius error: SPEC's right wheel is 0.5% large, 0.25% of distance)
    odom_scale_walk: float = 1e-4  # improved: random walk of those scales per update
    revisits: bool = False  # on a revisit, match the scan against the old part of the best
    # particle's map over a window scaled by the drift since it was last matched there, and
    # weigh every particle by its own old map (revisit.py; False: the filter before issue 14
    # item 2)
    revisit_age: float = 50.0  # cells first hit more than this many metres ago are old
    revisit_every: int = 2  # on a revisit, match the old part every this many updates
    revisit_stamp_every: int = 3  # stamp the cells a scan observes every this many updates (a
    # cell is seen by many scans in a row: its stamp is at most two updates late)
    revisit_var_along: float = 1e-3  # drift variance growth along the motion (m² per m)
    revisit_info_scale: float = 0.05  # the old-map fit's information times this
    revisit_temperature: float = 20.0  # the particles' old-map log-likelihood over this
    heading_margin: float = 0.03  # score gain by which a fit with the heading pull released
    # overrules the pulled fit (scanmatch.MatchParams.heading_margin); 0: off (an odometry
    # heading excursion of 1.65° over one update, kept by the firm pull, then turned every
    # street after: 1.5-1.7 m on three of 36 streams)

    def map_model(self) -> MapModel:
        """The inverse sensor model."""
        return MapModel(
            self.resolution, self.l_occ, self.l_free, -self.l_clamp, self.l_clamp,
            self.max_range_free,
        )  # fmt: skip

    def proposal_params(self) -> ProposalParams:
        """The improved proposal's settings."""
        return ProposalParams(
            sigma=self.proposal_sigma, points=self.proposal_points,
            match_range=self.match_range, iterations=self.proposal_iterations,
            temperature=self.proposal_temperature, spread=self.proposal_spread,
            point_sigma=self.proposal_point_sigma,
            odom_var_xy=self.odom_var_xy, odom_var_theta=self.odom_var_theta,
        )  # fmt: skip

    def revisit_params(self) -> RevisitParams:
        """The revisit match's settings."""
        return RevisitParams(
            age=self.revisit_age, var_along=self.revisit_var_along,
            info_scale=self.revisit_info_scale, temperature=self.revisit_temperature,
        )  # fmt: skip

    def match_params(self) -> MatchParams:
        """The scan matcher's settings."""
        return MatchParams(
            match_range=self.match_range, sigma=self.match_sigma, accept=self.match_accept,
            min_score=self.match_min_score, window_xy=self.match_window_xy,
            window_theta=self.match_window_theta, prior_xy=self.match_prior_xy,
            prior_theta=self.match_prior_theta, heading_margin=self.heading_margin,
            fault_margin=math.inf if self.fault_margin is None else self.fault_margin,
            wide_margin=self.match_wide_margin,
        )  # fmt: skip


PROPOSALS = ("refined", "improved")


@dataclass
class FilterDiagnostics:
    """Per filter update (diagnostics only, never read by the filter): the particles' spread
    (RMS distance from their mean position, m; standard deviation of the heading, rad), the
    effective sample size N_eff = 1/Σw² before resampling, and whether it resampled."""

    spread_xy: list[float] = field(default_factory=list)
    spread_theta: list[float] = field(default_factory=list)
    n_eff: list[float] = field(default_factory=list)
    resampled: list[bool] = field(default_factory=list)
    revisit: list[bool] = field(default_factory=list)  # the update found a revisit
    revisit_fixes: int = 0  # old-map fits that passed the gate and moved the pose
    last_old_loglik: np.ndarray | None = None  # on a revisit, each particle's log-likelihood
    # on its own old map (before resampling; None: no revisit)
    last_poses: np.ndarray | None = None  # the particles' poses of the last update, before
    # resampling
    last_ancestors: np.ndarray | None = None  # the particles kept by its resampling (None: it
    # did not resample)

    def record(self, poses: np.ndarray, n_eff: float, resampled: bool) -> None:
        """Append one update's figures (``poses`` before resampling)."""
        self.last_poses, self.last_ancestors = poses.copy(), None
        self.revisit.append(self.last_old_loglik is not None)
        xy = poses[:, :2] - poses[:, :2].mean(axis=0)
        dth = np.asarray(wrap_angle(poses[:, 2] - poses[0, 2]), dtype=float)
        self.spread_xy.append(float(np.sqrt(np.mean(np.sum(xy * xy, axis=1)))))
        self.spread_theta.append(float(np.std(dth)))
        self.n_eff.append(float(n_eff))
        self.resampled.append(bool(resampled))

    def summary(self) -> dict[str, float]:
        """Median and max spread, median and least N_eff, and the number of resamplings."""
        if not self.n_eff:
            return {}
        xy, th, ne = (np.asarray(a) for a in (self.spread_xy, self.spread_theta, self.n_eff))
        return {
            "spread_xy_median": float(np.median(xy)), "spread_xy_max": float(xy.max()),
            "spread_theta_median": float(np.median(th)), "spread_theta_max": float(th.max()),
            "n_eff_median": float(np.median(ne)), "n_eff_min": float(ne.min()),
            "resamplings": float(sum(self.resampled)), "updates": float(len(ne)),
            "revisits": float(sum(self.revisit)), "revisit_fixes": float(self.revisit_fixes),
        }  # fmt: skip


def low_variance_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices of the particles kept (Thrun's low-variance sampler)."""
    n = weights.shape[0]
    cum = np.cumsum(weights)
    cum[-1] = 1.0
    u = rng.uniform(0.0, 1.0 / n) + np.arange(n) / n
    return np.minimum(np.searchsorted(cum, u), n - 1)


class RbpfGrid:
    """The filter; follows :class:`ace_bt.stages.SlamStage`."""

    def __init__(self, params: RbpfGridParams, ctx: StageContext) -> None:
        if params.particles < 1:
            raise ValueError("rbpf_grid needs at least one particle")
        if params.proposal not in PROPOSALS:
            known = ", ".join(PROPOSALS)
            raise ValueError(f"rbpf_grid: proposal must be one of {known}, not {params.proposal!r}")
        self.params = params
        self.rng = ctx.rng
        self.model = params.map_model()
        self.match_params = params.match_params()
        self.proposal_params = params.proposal_params()
        self.revisit_params = params.revisit_params()
        self.drift = Drift(self.revisit_params)
        self.trail = Trail()
        self.old_before: float | None = None  # this update's old part: stamps up to this
        self.travelled = 0.0  # odometry distance so far (m): the map's stamps
        self.diagnostics = FilterDiagnostics()
        n = params.particles
        self.store = TileStore(n, stamped=params.revisits)
        self.poses = np.zeros((n, 3))
        self.logw = np.zeros(n)
        # improved: every particle's own odometry distance scale (a wheel-radius hypothesis,
        # selected with its particle; 1 with the refined proposal, which does not use it)
        self.scale = np.ones(n)
        if params.proposal == "improved" and params.odom_scale_sd > 0.0:
            self.scale = 1.0 + self.rng.normal(0.0, params.odom_scale_sd, n)
        self.best = 0
        self.trigger = Trigger(params.update_distance, params.update_angle)
        self.last_odom: Pose2D | None = None
        self.grid: OccupancyGrid | None = None
        self._shown: np.ndarray | None = None
        self.timings: dict[str, float] = {}  # seconds per part of the last update
        self._tracing = 0.0
        self._prev_odom: Odometry | None = None
        self._odom_jumped = False
        self.turn_bias = 0.0  # learnt odometry turn error (rad per metre)
        self.last_match = None
        self.updates = 0
        self.resamplings = 0
        self.refreshes = 0
        self._integrated_at = -math.inf

    # -- the stage protocol -----------------------------------------------------------
    def update(self, odom: Odometry, scan: LaserScan | None) -> PoseEstimate:
        """One control step: dead-reckon, and run a filter update when due."""
        self.trigger.observe(odom.pose)
        self._check_odometry(odom)
        updated = False
        if scan is not None and (self.last_odom is None or self.trigger.due):
            t0 = time.perf_counter()
            samples = scan_samples(scan, self.model)
            self._tracing = time.perf_counter() - t0
            if samples.n_occ >= self.params.min_returns:
                if self.last_odom is None:
                    self._first(samples)
                else:
                    self._step(odom.pose, samples)
                self.last_odom = odom.pose
                self.trigger.reset()
                self._render(odom.stamp)
                self._integrated_at = odom.stamp
                updated = True
        elif scan is not None and self._refresh_due(odom):
            self._refresh(odom, scan)
        if self.grid is None:
            self._render(odom.stamp)
        return PoseEstimate(odom.stamp, self.pose_now(odom.pose), self.grid, updated)

    def _check_odometry(self, odom: Odometry) -> None:
        """Flag a jump: a pose increment the reported velocities cannot explain."""
        prev, self._prev_odom = self._prev_odom, odom
        if prev is None:
            return
        dt = max(odom.stamp - prev.stamp, 0.0)
        d = odom.pose.relative_to(prev.pose)
        v, w = 0.5 * (odom.v + prev.v), 0.5 * (odom.omega + prev.omega)
        lin = math.hypot(d.x - v * dt, d.y)
        ang = abs(float(wrap_angle(d.theta - w * dt)))
        p = self.params
        if lin > p.jump_distance + 0.5 * abs(v) * dt or ang > p.jump_angle + 0.5 * abs(w) * dt:
            log.info(
                "odometry jump of %.2f m / %.1f° at t=%.2f", lin, math.degrees(ang), odom.stamp
            )
            self._odom_jumped = True

    def _refresh_due(self, odom: Odometry) -> bool:
        p = self.params
        return (
            p.refresh_period > 0.0
            and self.last_odom is not None
            and abs(odom.v) < p.still_speed
            and abs(odom.omega) < p.still_speed
            and odom.stamp - self._integrated_at >= p.refresh_period
        )

    def _refresh(self, odom: Odometry, scan: LaserScan) -> None:
        """Standing still: integrate the scan into every particle's map at its pose now, and
        nothing else (no matching, weighting or resampling: a scan from the same place says
        nothing new about the poses). Without it the map freezes while the robot waits, and
        the cells where people walked by stay occupied however long it sees them empty."""
        samples = scan_samples(scan, self.model)
        if samples.n_occ < self.params.min_returns:
            return
        moved = odom.pose.relative_to(self.last_odom)
        now = np.array([as_pose(q).compose(moved) for q in self.poses], dtype=float)
        flat = place(self.store, samples, now, self.params.resolution)
        integrate(self.store, flat, samples, self.model, self.travelled)
        self._render(odom.stamp)
        self._integrated_at = odom.stamp
        self.refreshes += 1

    def pose_now(self, odom: Pose2D) -> Pose2D:
        """The best particle's pose moved by the odometry since the last update."""
        if self.last_odom is None:
            return odom  # nothing integrated yet: the map frame is the odometry frame
        return as_pose(self.poses[self.best]).compose(odom.relative_to(self.last_odom))

    # -- parts of an update -----------------------------------------------------------
    def _first(self, samples) -> None:
        # every particle starts at the origin: integrate once and share the tiles
        one = TileStore(1, stamped=self.params.revisits)
        flat = place(one, samples, self.poses[:1], self.params.resolution)
        integrate(one, flat, samples, self.model, 0.0)
        self.store = one.broadcast(self.params.particles)

    def _step(self, odom: Pose2D, samples) -> None:
        p, t = self.params, {}
        t0 = time.perf_counter()
        raw = odom.relative_to(self.last_odom)
        trans = math.hypot(raw.x, raw.y)
        motion = Pose2D(raw.x, raw.y, raw.theta + self.turn_bias * trans)
        best_prev = as_pose(self.poses[self.best])
        self.last_match = None
        jumped = self._odom_jumped
        odom_motion = motion
        if p.scan_matching:
            predicted = best_prev.compose(motion)
            may_override = p.fault_margin is not None and self.updates >= p.fault_after
            self.last_match = match(
                self.store, self.best, p.resolution, samples.hits, predicted, self.match_params,
                trust_odometry=not self._odom_jumped, fault_override=may_override,
            )  # fmt: skip
            self._odom_jumped = False
            if self.last_match is not None:
                matched = self.last_match.pose.relative_to(best_prev)
                self._learn_turn_bias(matched, motion, trans)
                motion = matched
        self.travelled += trans
        old_fit, revisit = None, False
        if p.revisits:
            self.drift.grow(best_prev.theta, trans, abs(raw.theta))
            old_fit, revisit, motion = self._revisit(samples, best_prev, motion)
        self.diagnostics.last_old_loglik = None
        t1 = time.perf_counter()
        log_eta = None
        if p.proposal == "improved":
            log_eta = self._improved(samples, motion, odom_motion, jumped, trans)
        t_sampled = time.perf_counter()
        if log_eta is None:
            self.poses = sample_motion(
                self.poses, motion, (p.alpha1, p.alpha2, p.alpha3, p.alpha4), self.rng
            )
            t_sampled = time.perf_counter()
            m = self.last_match
            # on a revisit the particles are refined on the old cells the pose was fused with
            fit = old_fit or (m if m is not None and m.field is not None else None)
            if p.particle_refine > 0 and fit is not None:
                self.poses = refine_poses(
                    fit.field, fit.points, self.poses, self.match_params, p.particle_refine
                )
        t2 = time.perf_counter()
        flat = place(self.store, samples, self.poses, p.resolution)
        t3 = time.perf_counter()
        if log_eta is None:
            self._weigh(
                map_correlation(self.store, flat, samples, p.min_overlap, p.weigh_unseen_returns)
            )
        else:
            self._add_log_weights(log_eta)
        if revisit:
            old = old_log_likelihood(
                self.store, p.resolution, samples.hits, self.poses, self.old_before,
                self.revisit_params, self.match_params,
            )  # fmt: skip
            self.diagnostics.last_old_loglik = old
            self._add_log_weights(old)
        t4 = time.perf_counter()
        stamp = self.travelled if self.updates % p.revisit_stamp_every == 0 else None
        integrate(self.store, flat, samples, self.model, stamp)
        t5 = time.perf_counter()
        self._maybe_resample()
        t6 = time.perf_counter()
        t.update(scan_matching=t1 - t0, sampling=t_sampled - t1, refining=t2 - t_sampled)
        t.update(weighting=t4 - t3)
        # map integration: tracing the scan once, placing it at every particle (with copy on
        # write), and writing the log-odds
        t.update(integration=self._tracing + (t3 - t2) + (t5 - t4), resampling=t6 - t5)
        t.update(tracing=self._tracing, placing=t3 - t2)
        self.timings = t
        self.updates += 1

    def _revisit(self, samples, best_prev: Pose2D, motion: Pose2D):
        """The old-map fit of a revisit fused with the matched motion (:mod:`revisit`).
        Returns (the fit if it moved the pose, whether this is a revisit, the motion)."""
        x_loc = np.array(best_prev.compose(motion), dtype=float)
        rp = self.revisit_params
        passed = self.trail.revisits(x_loc[0], x_loc[1], self.travelled, rp)
        self.trail.add(x_loc[0], x_loc[1], self.travelled)
        self.old_before = None if passed is None else passed + rp.after
        if self.old_before is None or self.updates % self.params.revisit_every:
            return None, False, motion
        fit = match_old(
            self.store, self.best, self.params.resolution, samples.hits, x_loc, self.old_before,
            self.drift, rp, self.match_params,
        )  # fmt: skip
        if fit is None:
            return None, False, motion
        fused = self.drift.fuse(x_loc, fit)
        if fused is None:
            return None, True, motion
        self.diagnostics.revisit_fixes += 1
        return fit, True, as_pose(fused).relative_to(best_prev)

    def _improved(
        self, samples, matched: Pose2D, odom_motion: Pose2D, jumped: bool, trans: float
    ) -> np.ndarray | None:
        """The improved proposal (:mod:`proposal`): every particle starts at its pose moved by
        the best map's matched motion, is fitted to its own map with the odometry's motion as
        the prior (after a jump, the matched motion: the odometry is not trusted), and is drawn
        from the fit's Gaussian. Returns log η per particle (None: too few returns; the caller
        falls back to the motion model)."""
        start = _compose(self.poses, matched)
        if jumped or self.params.prior_on_match:
            predicted = start
        else:
            predicted = _compose(self.poses, odom_motion, self.scale)
        walk = self.rng.normal(0.0, self.params.odom_scale_walk, self.scale.shape)
        self.scale = self.scale + walk
        prior = odometry_precision(self.poses, trans, abs(odom_motion.theta), self.proposal_params)
        if jumped:
            prior = prior * 1e-2  # a slipped odometry's prediction is only a hint
        prop = improved_proposal(
            self.store, self.params.resolution, samples.hits, start, predicted, prior,
            self.proposal_params, self.rng,
        )  # fmt: skip
        if prop is None:
            return None
        self.poses = prop.sampled
        return prop.log_eta

    def _add_log_weights(self, loglik: np.ndarray) -> None:
        self.logw = self.logw + loglik
        self.logw -= self.logw.max()
        self.best = int(np.argmax(self.logw))

    def _learn_turn_bias(self, matched: Pose2D, predicted: Pose2D, trans: float) -> None:
        """Track the odometry's systematic turn per metre (a wheel-radius error) from good
        matches, so the prediction the matcher is pulled towards is calibrated."""
        m = self.last_match
        if m is None or m.method != "local" or trans < 0.2 or self.params.turn_bias_gain <= 0:
            return
        r = float(wrap_angle(matched.theta - predicted.theta)) / trans
        lim = self.params.turn_bias_max
        b = self.turn_bias + self.params.turn_bias_gain * r
        self.turn_bias = min(lim, max(-lim, b))

    def _weigh(self, rho: np.ndarray) -> None:
        ok = np.isfinite(rho)
        if not ok.any():
            return
        lik = np.maximum(np.where(ok, rho, 0.0), self.params.rho_floor)
        loglik = self.params.sharpness * np.log(lik)
        loglik[~ok] = loglik[ok].mean()  # no overlap: neutral
        self.logw = self.logw + loglik
        self.logw -= self.logw.max()
        self.best = int(np.argmax(self.logw))

    def _maybe_resample(self) -> None:
        w = np.exp(self.logw - self.logw.max())
        w /= w.sum()
        n = w.shape[0]
        n_eff = 1.0 / float(np.sum(w * w))
        resample = n_eff < self.params.resample_ratio * n
        self.diagnostics.record(self.poses, n_eff, resample)
        if not resample:
            return
        idx = low_variance_resample(w, self.rng)
        self.diagnostics.last_ancestors = idx
        self.poses = self.poses[idx]
        self.scale = self.scale[idx]
        self.store.resample(idx)
        self.logw = np.zeros(n)
        self.best = int(np.flatnonzero(idx == self.best)[0])
        self.resamplings += 1

    def _render(self, stamp: float) -> None:
        if self.store.table.shape[1] == 0:
            self.store.ensure_cells(0, 0, 0, 0)
        self.grid, self._shown = self.store.render(
            self.best, self.grid, self._shown, self.params.resolution
        )
        self.store.clear_written()
        self.grid.stamp = stamp


def _compose(poses: np.ndarray, delta: Pose2D, scale: np.ndarray | float = 1.0) -> np.ndarray:
    """Every pose (P, 3) moved by ``delta`` (in its own frame), its translation times
    ``scale`` (per pose)."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    out = np.empty_like(poses)
    dx, dy = delta.x * scale, delta.y * scale
    out[:, 0] = poses[:, 0] + c * dx - s * dy
    out[:, 1] = poses[:, 1] + s * dx + c * dy
    out[:, 2] = wrap_angle(poses[:, 2] + delta.theta)
    return out


@hookimpl
def ace_slam_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="rbpf_grid",
            stage="slam",
            factory=RbpfGrid,
            params=RbpfGridParams,
            summary="Rao-Blackwellized particle filter with per-particle grids (ACE §III.A)",
        )
    ]


__all__ = ["FilterDiagnostics", "RbpfGrid", "RbpfGridParams", "low_variance_resample"]
