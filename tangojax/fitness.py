"""Fitness of §5.1, equation (2), for whole populations in one jitted, vmapped call.

Higher is better. One evaluation of n genomes runs n × trials × 2 pushed walks (forward and
backward) as ONE flat vmap axis over `sim.rollout`; per individual and trial the worse direction
counts, and trials are averaged (§5.1 steps 4–5). Within a generation every individual meets the
same trials (common random numbers: same target speeds and noise keys), so selection compares
bodies and controllers, not luck. Given a device mesh, that flat axis is split over its devices
(`tangojax.shard`), and the per-individual reduction runs on the gathered results.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from tangojax import body, controller, limits, shard, sim
from tangojax.trials import fast_trials_mask, heavy_trials_mask
from tangojax.trials import scenarios as trial_scenarios

NUM_GENES = sim.NUM_GENES
DIRECTION_SCORES = limits.DIRECTION_SCORES
FITNESS_UNITS = ("body", "unloaded", "si")
TORQUE_MEASURES = ("applied", "cap")
PITCH_REFERENCES = limits.PITCH_REFERENCES


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """Static evaluation settings (hashable)."""

    trials: int = 10  # repeats of the forward/backward pair (paper: 10)
    episode_seconds: float = 10.0
    min_speed_m_s: float = 0.1  # desired speeds are drawn uniformly from [min, max]
    max_speed_m_s: float = 0.3
    fitness_units: str = "body"  # units of p, z, f in equation (2): FITNESS_UNITS (see below)
    # which torque p of equation (2) means: "applied" (|τ| the servos exerted) or "cap" (the
    # maximum torque the network gave its motors, Fig. 2's input and ODE's fmax, which ODE does
    # not report back; sim.Result.mean_torque_cap_nm): TORQUE_MEASURES
    torque_measure: str = "applied"
    # what x of equation (2) measures the torso's pitch from (PITCH_REFERENCES): "upright" (mean
    # |pitch|, the paper) or "push", the lean at which gravity cancels the push's moment about
    # the hip (sim.push_lean_rad), so that leaning into the push is not charged (session 35)
    pitch_reference: str = "upright"
    # e of equations (3) and (4) in every trial during evolution, a fraction in limits.NOISE:
    # the paper tests noise after evolution (Fig. 5) and evolves without it (EVOLUTION.md, s. 40)
    internal_noise: float = 0.0
    external_noise: float = 0.0
    early_exit: bool = True  # stop a batch once all its walks fell (sim.SimConfig.early_exit)
    # controller.Wiring, flat so that flags and champion.npz metadata stay scalars
    knee_pressure: str = controller.PAPER.knee_pressure
    knee_extend_rad_s: float = controller.PAPER.knee_extend_rad_s
    push_off_deadzone: float = controller.PAPER.push_off_deadzone
    ankle_torque_nm: float = controller.PAPER.ankle_torque_nm
    hip_torque_nm: float = controller.PAPER.hip_torque_nm
    max_flight_s: float = float("inf")  # sim.SimConfig.max_flight_s: a longer hop is a fall
    # where the push acts (sim.PUSH_POINTS): the torso's COM ("com", default) or the hip ("hip",
    # no moment about the hips; a genome carried at nearly the same ratio, EVOLUTION session 34)
    push_point: str = "com"
    # the push's saturation, N (sim.SimConfig.push_max_n): §5.1 pushes "with just enough force
    # to reach" the target; at 250 N a lean into the push held it off (session 38's brace)
    push_max_n: float = sim.SimConfig.push_max_n
    # how a trial's forward and backward walks combine: "worse" (the paper's §5.1 step 4), "mean",
    # or one direction only ("forward", "backward": a curriculum stage; both are still walked)
    direction_score: str = "worse"
    # the first `standing_trials` of the `trials` have a 0 m/s target (no push at all), so that
    # standing still (Fig. 4's valley) counts in every evaluation, not only when U[min, max]
    # happens to draw ≈ 0; 0 is the paper's setting
    standing_trials: int = 0
    # each trial carries an extra torso load drawn from U[0, max_load_pct] % of the body's own
    # (unloaded) mass, the same fraction for every individual and both directions; §5.3 evolves
    # unloaded (0, the paper) and Fig. 6 then walks with up to 200 %. In "body" units p and f
    # are measured against the loaded weight, so carrying is not scored as wasted torque
    max_load_pct: float = 0.0
    # the last `heavy_trials` pushed trials carry exactly max_load_pct instead of a draw, which
    # exceeds 150 % of 200 % in only a quarter of the trials (results/EVOLUTION.md, session 16)
    heavy_trials: int = 0
    # what the heavy trials carry, % of body mass (0: max_load_pct). At a fixed 200 % every
    # member of A79 fell within about 4 s forward, so those trials ranked no one; at 170 % the
    # same members' heavy scores spread as widely as light trials' (EVOLUTION.md, session 48),
    # hence a staircase of runs, each seeded from the last, that raises this towards 200
    heavy_load_pct: float = 0.0
    # how long each heavy trial lasts, s (0: episode_seconds): a loaded fall then costs more t,
    # but t weighs the trial more too (sessions 17–18); the batch then runs this long
    heavy_seconds: float = 0.0
    # how the heavy trials' two walks combine ("": as direction_score); loaded genomes fell
    # backward, so the worse of two gave no signal (session 17); "forward" scores Fig. 6's walk
    heavy_direction_score: str = ""
    # the heavy trials' push target, m/s (0: drawn as the others'; Fig. 6 pushes to 0.25)
    heavy_speed_m_s: float = 0.0
    # how much each heavy trial weighs in the mean over trials (1: as any other). Equation (2)
    # divides a trial by 1 + p, so a relative torque cut is worth about as much in any trial,
    # and with 2 heavy trials of 10 the GA lowered the unloaded torque, not the loaded one
    # (results/EVOLUTION.md, session 20); Fig. 6's ratio needs the loaded one lower
    heavy_weight: float = 1.0
    # the `fast_trials` pushed trials right after the standing ones are pushed to exactly
    # fast_speed_m_s (0: max_speed_m_s) and carry no load: A40's cheap 200 % carriers lost
    # -0.3 m/s, which the drawn speeds test in few trials (results/EVOLUTION.md, session 19)
    fast_trials: int = 0
    fast_speed_m_s: float = 0.0
    # > 0: the fast trials' targets are spread evenly from this to fast_speed_m_s, m/s (one fast
    # trial: fast_speed_m_s). A44's cheapest 200 % carriers walked +-0.3 m/s, the fast trials'
    # speed, but fell at -0.25 (results/EVOLUTION.md, session 21). 0: all at fast_speed_m_s
    fast_min_speed_m_s: float = 0.0
    # how much each fast trial weighs in the mean over trials (1: as any other): a fall there
    # costs its share of t, and the cheap 200 % carriers fell there (sessions 25–26)
    fast_weight: float = 1.0
    # how the fast trials' two walks combine ("": as direction_score). Under the worse of two a
    # forward fall costs only its gap to a backward fall, and G16's champion fell forward at
    # +0.25 m/s in half of all keys (results/EVOLUTION.md, session 36); "mean" charges each
    # direction's fall in full (with fast_weight 2, as much as "worse" charges the backward one)
    fast_direction_score: str = ""

    def wiring(self) -> controller.Wiring:
        # by name, from Wiring's own fields: a new wiring switch cannot be dropped here
        names = (f.name for f in dataclasses.fields(controller.Wiring))
        return controller.Wiring(**{k: getattr(self, k) for k in names})

    def fast_top_speed_m_s(self) -> float:
        """The fast trials' (top) push target, m/s: fast_speed_m_s, else max_speed_m_s."""
        return self.fast_speed_m_s or self.max_speed_m_s

    def heavy_pct(self) -> float:
        """The load each heavy trial carries, % of body mass: heavy_load_pct, else max_load_pct."""
        return self.heavy_load_pct or self.max_load_pct

    def longest_seconds(self) -> float:
        """The longest walk of an evaluation, s: the heavy trials' if they last longer."""
        return max(self.episode_seconds, self.heavy_seconds if self.heavy_trials else 0.0)

    def sim_config(self) -> sim.SimConfig:
        return sim.SimConfig(seconds=self.longest_seconds(), early_exit=self.early_exit,
                             wiring=self.wiring(), max_flight_s=self.max_flight_s,
                             push_point=self.push_point,
                             push_max_n=self.push_max_n)  # fmt: skip

    def validate(self) -> None:
        """Raise ValueError naming the offending field."""
        if self.trials < 1:
            raise ValueError(f"trials must be ≥ 1, got {self.trials}")
        if not self.episode_seconds > 0:
            raise ValueError(f"episode_seconds must be > 0, got {self.episode_seconds}")
        if not 0 <= self.standing_trials <= self.trials:
            raise ValueError(f"standing_trials must be in [0, trials = {self.trials}], "
                             f"got {self.standing_trials}")  # fmt: skip
        if not 0 <= self.min_speed_m_s <= self.max_speed_m_s:
            raise ValueError("min_speed_m_s must be ≥ 0 and ≤ max_speed_m_s")
        if self.fitness_units not in FITNESS_UNITS:
            raise ValueError(f"fitness_units must be one of {', '.join(FITNESS_UNITS)}, "
                             f"got {self.fitness_units!r}")  # fmt: skip
        if self.torque_measure not in TORQUE_MEASURES:
            raise ValueError(f"torque_measure must be one of {', '.join(TORQUE_MEASURES)}, "
                             f"got {self.torque_measure!r}")  # fmt: skip
        finite = ("max_load_pct", "heavy_load_pct", "heavy_seconds", "heavy_speed_m_s")
        for name in finite + ("fast_speed_m_s",):
            if not 0 <= getattr(self, name) < float("inf"):
                raise ValueError(f"{name} must be a finite value ≥ 0, got {getattr(self, name)}")
        pushed = self.trials - self.standing_trials
        if not 0 <= self.heavy_trials <= pushed:
            raise ValueError(f"heavy_trials must be in [0, trials - standing_trials = {pushed}], "
                             f"got {self.heavy_trials}")  # fmt: skip
        free = pushed - self.heavy_trials
        if not 0 <= self.fast_trials <= free:
            raise ValueError(f"fast_trials must be in [0, trials - standing_trials - heavy_trials "
                             f"= {free}], got {self.fast_trials}")  # fmt: skip
        top = self.fast_top_speed_m_s()
        if not 0 <= self.fast_min_speed_m_s <= top:
            raise ValueError(f"fast_min_speed_m_s must be in [0, the fast trials' speed = "
                             f"{top}], got {self.fast_min_speed_m_s}")  # fmt: skip
        if self.heavy_trials and not self.max_load_pct > 0:
            raise ValueError("heavy_trials needs max_load_pct > 0 (the load they carry)")
        for name in ("heavy_direction_score", "fast_direction_score"):
            if getattr(self, name):
                check_direction_score(getattr(self, name), name)
        for name in ("heavy_weight", "fast_weight"):
            if not 0 < getattr(self, name) < float("inf"):
                raise ValueError(f"{name} must be a finite value > 0, got {getattr(self, name)}")
        for name, group, verb in (  # a setting of a trial group that the config has none of
            ("fast_speed_m_s", "fast_trials", "sets"),
            ("fast_min_speed_m_s", "fast_trials", "sets"),
            ("fast_weight", "fast_trials", "weighs"),
            ("fast_direction_score", "fast_trials", "sets"),
            ("heavy_load_pct", "heavy_trials", "loads"),
            ("heavy_seconds", "heavy_trials", "lengthens"),
            ("heavy_direction_score", "heavy_trials", "sets"),
            ("heavy_speed_m_s", "heavy_trials", "sets"),
            ("heavy_weight", "heavy_trials", "weighs"),
        ):
            if getattr(self, name) != getattr(EvalConfig, name) and not getattr(self, group):
                raise ValueError(f"{name} needs {group} > 0 (the trials it {verb})")
        limits.check_noise("internal_noise", self.internal_noise)
        limits.check_noise("external_noise", self.external_noise)
        self.wiring().validate()
        if not self.max_flight_s > 0:
            raise ValueError(f"max_flight_s must be > 0, got {self.max_flight_s}")
        limits.check_push_point(self.push_point)
        limits.check_push_max_n(self.push_max_n)
        limits.check_pitch_reference(self.pitch_reference)
        check_direction_score(self.direction_score)


def fitness_from_result(r: sim.Result, units: str = "body", torque: str = "applied",
                        pitch: str = "upright") -> jax.Array:  # fmt: skip
    """Equation (2): t · 1/(1+p) · 1/(1+z) · 1/(1+x) · 1/(1+f); 0 for a diverged walk.

    The paper leaves the units of p, z and f open (ODE units). With `units="si"` they are N·m,
    m/s² and N; then p ≈ 10²–10³ swamps t and evolution learns to fall at once with slack joints.
    `units="body"` (default) measures each against the body itself, keeping the equation's form:
    p / (m·g·h) (torque per the torque gravity exerts on the body at hip height h), z / g,
    f / (m·g); x is in radians either way. Under a §5.3 load m is the loaded mass in "body"
    units, so the torque of carrying is measured against the heavier weight and costs less p
    per N·m; `units="unloaded"` takes m without the load, so p counts every N·m alike, as Fig. 6
    does (and f the push), the same as "body" when nothing is carried. `torque` picks p's
    torque (`EvalConfig.torque_measure`), `pitch` x's reference (`EvalConfig.pitch_reference`).
    """
    t, p, z, x, f = fitness_terms(r, units, torque, pitch)
    fit = t / (1.0 + p) / (1.0 + z) / (1.0 + x) / (1.0 + f)
    return jnp.where(r.diverged | ~jnp.isfinite(fit), 0.0, fit)


def fitness_terms(r: sim.Result, units: str = "body", torque: str = "applied",
                  pitch: str = "upright"):  # fmt: skip
    """(t, p, z, x, f) of equation (2) in `units`, p of `torque`, x from `pitch`'s reference
    (see `fitness_from_result`):
    each penalty divides the fitness by 1 + its value, so the largest one costs the most."""
    if torque not in TORQUE_MEASURES:
        raise ValueError(f"torque must be one of {', '.join(TORQUE_MEASURES)}, got {torque!r}")
    p = r.mean_torque_nm if torque == "applied" else r.mean_torque_cap_nm
    z, f = r.mean_abs_hip_acc_z_m_s2, r.mean_push_force_n
    if units in ("body", "unloaded"):
        mass_kg = r.body_mass_kg if units == "body" else r.body_mass_kg - r.load_kg
        weight = mass_kg * sim.GRAVITY_M_S2
        p, z, f = p / (weight * r.hip_height_m), z / sim.GRAVITY_M_S2, f / weight
    elif units != "si":
        raise ValueError(f"units must be one of {', '.join(FITNESS_UNITS)}, got {units!r}")
    limits.check_pitch_reference(pitch)
    x = r.mean_abs_pitch_rad if pitch == "upright" else r.mean_abs_pitch_from_push_lean_rad
    return r.seconds_walked, p, z, x, f


def combine_directions(per_dir: jax.Array, how: str = "worse") -> jax.Array:
    """(…, 2) fitness of the (forward, backward) walks -> (…,) by `how` (EvalConfig)."""
    check_direction_score(how)
    if how == "worse":
        return per_dir.min(axis=-1)
    if how == "mean":
        return per_dir.mean(axis=-1)
    return per_dir[..., 0 if how == "forward" else 1]


def check_direction_score(how: str, name: str = "direction_score") -> None:
    """ValueError naming `name` unless `how` is one of DIRECTION_SCORES."""
    if how not in DIRECTION_SCORES:
        raise ValueError(f"{name} must be one of {', '.join(DIRECTION_SCORES)}, got {how!r}")


def _walker(cfg: EvalConfig, base_model, mesh):
    """-> walks(scenarios) -> flat Result, on one device or split over `mesh`."""
    scfg = cfg.sim_config()
    m = body.base_model() if base_model is None else base_model
    sharded = shard.spans_devices(mesh)
    if sharded:  # the model lives on one device: copy it to every device of the mesh
        m = shard.put_replicated(m, mesh)

    def walk(s, model):
        return sim.rollout(model, s, scfg)[0]

    def walks(sc):
        if sharded:  # each device's slice in CPU-sized sub-batches too (sim.CPU_WALK_CHUNK)
            return shard.map_batch(walk, sc, mesh, m, local_map=sim.map_walks)
        return sim.map_walks(walk, sc, m)

    if cfg.longest_seconds() > cfg.episode_seconds:  # static: equal walks keep their order
        return by_duration(walks, mesh.size if sharded else 1)
    return walks


def by_duration(walks, devices: int = 1):
    """`walks` run on the scenarios sorted by `duration_s`, its results put back in their order:
    the CPU's sub-batches (`sim.map_walks`) each last as long as their longest walk, so the
    long walks go together and the short ones do not wait for them. With `devices` > 1 dealt
    out round-robin (when they divide the batch), so that each device's contiguous slice
    (`shard.map_batch`) is sorted and holds its share of the long walks, not all of them."""

    def sorted_walks(sc):
        order = jnp.argsort(sc.duration_s, stable=True)
        n = order.shape[0]
        if devices > 1 and n % devices == 0:  # static shapes
            order = order.reshape(n // devices, devices).T.reshape(n)
        res = walks(jax.tree.map(lambda a: a[order], sc))
        back = jnp.argsort(order)
        return jax.tree.map(lambda a: a[back], res)

    return sorted_walks


def trial_scores(res: sim.Result, cfg: EvalConfig) -> jax.Array:
    """(…, trials, 2) walks -> (…, trials): equation (2) of each trial, its two walks combined
    as `cfg` combines them (direction_score; the heavy and fast trials' own rules if set)."""
    per_dir = fitness_from_result(res, cfg.fitness_units, cfg.torque_measure, cfg.pitch_reference)
    per_trial = combine_directions(per_dir, cfg.direction_score)
    for how, mask in ((cfg.heavy_direction_score, heavy_trials_mask),
                      (cfg.fast_direction_score, fast_trials_mask)):  # fmt: skip
        if how not in ("", cfg.direction_score):  # static
            per_trial = jnp.where(mask(cfg), combine_directions(per_dir, how), per_trial)
    return per_trial


def _reduce(res: sim.Result, n: int, cfg: EvalConfig):
    """Flat walks of n genomes -> (fitness (n,), Result (n, trials, 2))."""
    axes = (n, cfg.trials, 2)  # (individual, trial, direction, …)
    res = jax.tree.map(lambda a: a.reshape(axes + a.shape[1:]), res)
    per_trial = trial_scores(res, cfg)
    if cfg.heavy_weight != 1 or cfg.fast_weight != 1:  # static
        w = jnp.where(heavy_trials_mask(cfg), cfg.heavy_weight, 1.0)  # (trials,)
        w = jnp.where(fast_trials_mask(cfg), cfg.fast_weight, w)  # the groups are disjoint
        return (per_trial * w).sum(axis=1) / w.sum(), res  # weighted mean over trials
    return per_trial.mean(axis=1), res  # over trials


def make_evaluate(cfg: EvalConfig, base_model=None, mesh=None):
    """`evaluate(key, genomes (n, NUM_GENES)) -> (fitness (n,), Result (n, trials, 2))`, jitted.

    With a `mesh` of several devices (`tangojax.shard.make_mesh`) the flat walks are split over
    it, padded to a multiple of its size; the results are gathered (and the padding dropped)
    before the per-individual reduction (exactness: see `tangojax.shard`).
    """
    cfg.validate()
    walks = _walker(cfg, base_model, mesh)

    @jax.jit
    def evaluate(key, genomes):
        return _reduce(walks(trial_scenarios(key, genomes, cfg)), genomes.shape[0], cfg)

    return evaluate


def make_fitness_fn(cfg: EvalConfig, base_model=None, mesh=None):
    """`fitness_fn(key, genomes (n, NUM_GENES)) -> (n,)`, higher is better: for `tangojax.ga`."""
    evaluate = make_evaluate(cfg, base_model, mesh)

    def fitness_fn(key, genomes):
        return evaluate(key, genomes)[0]

    return fitness_fn


SELECT_STREAM = 0x5E1EC7  # folded into the selection seed: its draws are no training draws


def select_key(seed: int = 0) -> jax.Array:
    """The one fixed key (raw uint32[2]) of `make_select_fn(…, seed)`'s selection trials."""
    return jax.random.fold_in(jax.random.PRNGKey(seed), SELECT_STREAM)


def select_config(cfg: EvalConfig, trials: int) -> EvalConfig:
    """`cfg` with `trials` trials, the unpushed, heaviest and fast shares of them kept (rounded;
    at least one heaviest and one fast trial if `cfg` has any, so that the champion is chosen
    carrying the load and walking fast)."""

    def share(k: int, room: int, at_least: int) -> int:
        return min(max(round(k * trials / cfg.trials), at_least if k else 0), room)

    standing = share(cfg.standing_trials, trials, 0)
    heavy = share(cfg.heavy_trials, trials - standing, 1)
    fast = share(cfg.fast_trials, trials - standing - heavy, 1)
    fast_speed = cfg.fast_speed_m_s if fast else 0.0  # a value without trials is refused
    fast_min = cfg.fast_min_speed_m_s if fast else 0.0
    return dataclasses.replace(cfg, trials=trials, standing_trials=standing, heavy_trials=heavy,
                               fast_trials=fast, fast_speed_m_s=fast_speed,
                               fast_min_speed_m_s=fast_min)  # fmt: skip


def make_select_fn(cfg: EvalConfig, trials: int, seed: int = 0, base_model=None, mesh=None):
    """-> a `tangojax.champion.SelectFn`, jitted: `select_fn(key, genomes (n, NUM_GENES),
    candidates (k, NUM_GENES)) -> (fitness (n,), scores (k,))`, higher is better.

    fitness is `make_evaluate(cfg)`'s; scores are the same equation on `trials` trials
    (`select_config`) that are the SAME at every call (one fixed key from `seed`). Both sets of
    walks, n × cfg.trials × 2 and k × trials × 2, run as ONE batch.
    """
    cfg.validate()
    scfg = select_config(cfg, trials)
    scfg.validate()
    walks = _walker(cfg, base_model, mesh)  # scfg differs in trial counts only: one rollout
    fixed = select_key(seed)

    @jax.jit
    def select_fn(key, genomes, candidates):
        k_fixed = fixed
        if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):  # match the caller's key kind
            k_fixed = jax.random.wrap_key_data(fixed)
        train = trial_scenarios(key, genomes, cfg)
        test = trial_scenarios(k_fixed, candidates, scfg)
        res = walks(jax.tree.map(lambda a, b: jnp.concatenate([a, b]), train, test))
        m = genomes.shape[0] * cfg.trials * 2
        fit, _ = _reduce(jax.tree.map(lambda a: a[:m], res), genomes.shape[0], cfg)
        scores, _ = _reduce(jax.tree.map(lambda a: a[m:], res), candidates.shape[0], scfg)
        return fit, scores

    return select_fn
