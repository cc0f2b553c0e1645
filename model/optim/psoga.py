"""PSOGA: hybrid particle-swarm / genetic-algorithm optimiser (paper Sec. 4.1, Fig. 6).

Two populations search the unit box [0, 1]^d side by side and exchange their best points:

* a particle swarm of the aging-leader kind, split into subgroups S1 (10 %, follows the GA
  best), S2 (10 %, follows the PSO best) and S3 (80 %, follows the overall best). When the
  swarm best stalls for 4 iterations, two challengers are created; 12.5 % + 12.5 % of S3
  follow them and 25 % of S3 receive a normal random velocity kick;
* a binary genetic algorithm (tournament selection with replacement, two children per pair,
  crossover, bit-flip mutation). When the PSO holds the better best, children of
  (PSO best x GA best) replace 10 % of the generation; when the GA stalls for 3
  generations, 20 % of the children mutate with triple probability.

The optimiser is generic: it knows a :class:`model.optim.types.Problem` only through its
bounds and a batch cost function, and it never imports the physics. Everything the paper leaves open is a
named field of :class:`PSOGAOptions`; ``docs/optimizer.md`` lists each with its reason.

Iteration 0 evaluates the random initial populations; each later iteration is one PSO
update plus one GA generation, evaluated together in ONE evaluator call of N rows (+2 when
challengers are created), so a parallel backend sees large batches. Rows of that batch:
``[PSO particles (n_pso) | challengers (0 or 2) | GA children (n_ga)]``.

Determinism: a single ``numpy.random.Generator(PCG64(seed))`` drives every draw; the same
seed, options and costs give bitwise identical results, and a run resumed from a
checkpoint continues exactly as if it had never stopped.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .stepper import OptionsMixin, SteppingOptimizer
from .types import IterationState, Population, Problem, json_scalar

__all__ = ["PSOGA", "PSOGAOptions", "subgroup_sizes"]


# --------------------------------------------------------------------------------------
# Options
# --------------------------------------------------------------------------------------
_BOUND_MODES = ("clip", "reflect", "random")
_RANDOM_MODES = ("per_dimension", "per_particle")
_CROSSOVERS = ("single_point", "two_point", "uniform")


@dataclass(frozen=True)
class PSOGAOptions(OptionsMixin):
    """Every tunable of PSOGA. Paper values are marked (Sec. 4.1); the rest are choices
    the paper leaves open (reasons in docs/optimizer.md).

    Population
    ----------
    particles : total population N (paper Sec. 5 uses 10,000).
    pso_share : fraction of N in the PSO swarm; the rest is the GA population.

    PSO (velocity v = r1 w v + r2 c1 (pbest - x) + r3 c2 (leader - x))
    ---------------------------------------------------------------------
    inertia (w), cognitive (c1), social (c2) : coefficients.
    random_coefficients : "per_dimension" (r drawn per particle and per dimension) or
        "per_particle" (one r per particle and term).
    initial_velocity : initial v ~ U(-a, a) per component, a in unit-box widths.
    velocity_clamp : |v| per component is limited to this (unit-box widths); None = off.
    bounds : "clip" (clip x to [0, 1] and zero that velocity component), "reflect"
        (mirror x, reverse the velocity component) or "random" (redraw the component
        uniformly, zero its velocity).
    s1_share, s2_share : sizes of S1 (leader GA best) and S2 (leader PSO best) [paper 0.1].
    pso_stall_iterations : stall length that creates challengers [paper 4].
    challenger_share : each challenger's follower subset, share of S3 [paper 0.125].
    kick_share : share of S3 given a velocity kick [paper 0.25].
    kick_sigma : standard deviation of the kick (unit-box widths).
    challenger_redraw_prob : per-dimension probability that a challenger's coordinate is
        redrawn uniformly (ALC-PSO construction); None = 1/d. At least one is redrawn.
    challenger_lifespan : iterations a challenge lasts unless it beats the leader first.

    GA
    --
    bits_per_variable : genes per variable (resolution 1/(2^bits - 1) of the range).
    gray_code : genes are Gray-coded (neighbouring values differ by one bit).
    tournament_size : individuals drawn (with replacement) per tournament.
    crossover : "single_point" | "two_point" | "uniform".
    crossover_prob : probability that a pair is crossed (else children copy parents).
    mutation_prob : bit-flip probability; None = 1/(d * bits_per_variable).
    elitism : best individuals of the previous generation that replace the worst children.
    exchange_share : share of the generation replaced by children of (PSO best x GA best)
        when the PSO best is better [paper 0.1].
    ga_stall_iterations : GA stall length that boosts mutation [paper 3].
    boosted_share : share of children with boosted mutation [paper 0.2].
    boosted_factor : factor on the mutation probability [paper 3].

    Robustness
    ----------
    nan_cost : finite cost given to non-finite results; None = problem.infeasible_cost if
        defined, else 1e6 (:data:`model.optim.types.DEFAULT_NAN_COST`).
    improvement_rtol : a best counts as improved when it falls by more than
        rtol * |best| (0 = any strict decrease). Used by both stall counters.
    """

    particles: int = 10_000
    pso_share: float = 0.5
    # PSO
    inertia: float = 0.8
    cognitive: float = 1.5
    social: float = 1.5
    random_coefficients: str = "per_dimension"
    initial_velocity: float = 0.1
    velocity_clamp: float | None = 0.5
    bounds: str = "clip"
    s1_share: float = 0.1
    s2_share: float = 0.1
    pso_stall_iterations: int = 4
    challenger_share: float = 0.125
    kick_share: float = 0.25
    kick_sigma: float = 0.1
    challenger_redraw_prob: float | None = None
    challenger_lifespan: int = 4
    # GA
    bits_per_variable: int = 16
    gray_code: bool = True
    tournament_size: int = 2
    crossover: str = "single_point"
    crossover_prob: float = 1.0
    mutation_prob: float | None = None
    elitism: int = 1
    exchange_share: float = 0.1
    ga_stall_iterations: int = 3
    boosted_share: float = 0.2
    boosted_factor: float = 3.0
    # robustness
    nan_cost: float | None = None
    improvement_rtol: float = 0.0

    def __post_init__(self):
        def bad(name, allowed):
            raise ValueError(f"PSOGAOptions.{name} = {getattr(self, name)!r} is not allowed; {allowed}")

        if not isinstance(self.particles, (int, np.integer)) or self.particles < 4:
            bad("particles", "need an integer >= 4")
        for name in ("pso_share",):
            v = getattr(self, name)
            if not (0.0 < v < 1.0):
                bad(name, "need 0 < value < 1")
        for name in ("s1_share", "s2_share", "challenger_share", "kick_share", "exchange_share",
                     "boosted_share", "crossover_prob"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                bad(name, "need 0 <= value <= 1")
        if self.s1_share + self.s2_share > 1.0:
            bad("s2_share", f"s1_share + s2_share must be <= 1 (s1_share = {self.s1_share})")
        if 2 * self.challenger_share + self.kick_share > 1.0:
            bad("kick_share", f"2*challenger_share + kick_share must be <= 1 "
                              f"(challenger_share = {self.challenger_share})")
        for name in ("inertia", "cognitive", "social", "initial_velocity", "kick_sigma",
                     "improvement_rtol"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                bad(name, "need a finite number >= 0")
        if self.velocity_clamp is not None and not (self.velocity_clamp > 0 and math.isfinite(self.velocity_clamp)):
            bad("velocity_clamp", "need None or a finite number > 0")
        if self.random_coefficients not in _RANDOM_MODES:
            bad("random_coefficients", f"allowed: {', '.join(_RANDOM_MODES)}")
        if self.bounds not in _BOUND_MODES:
            bad("bounds", f"allowed: {', '.join(_BOUND_MODES)}")
        if self.crossover not in _CROSSOVERS:
            bad("crossover", f"allowed: {', '.join(_CROSSOVERS)}")
        for name in ("pso_stall_iterations", "challenger_lifespan", "ga_stall_iterations",
                     "tournament_size"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 1:
                bad(name, "need an integer >= 1")
        if not isinstance(self.elitism, (int, np.integer)) or self.elitism < 0:
            bad("elitism", "need an integer >= 0")
        if not isinstance(self.bits_per_variable, (int, np.integer)) or not (2 <= self.bits_per_variable <= 32):
            bad("bits_per_variable", "need an integer in [2, 32]")
        if self.challenger_redraw_prob is not None and not (0.0 < self.challenger_redraw_prob <= 1.0):
            bad("challenger_redraw_prob", "need None or 0 < value <= 1")
        if self.mutation_prob is not None and not (0.0 <= self.mutation_prob <= 1.0):
            bad("mutation_prob", "need None or 0 <= value <= 1")
        if not (self.boosted_factor >= 1.0 and math.isfinite(self.boosted_factor)):
            bad("boosted_factor", "need a finite number >= 1")
        if self.nan_cost is not None and not math.isfinite(self.nan_cost):
            bad("nan_cost", "need None or a finite number")



def _round_count(share: float, n: int) -> int:
    """Round share*n half-up (Python's round() is banker's rounding: 0.5 -> 0)."""
    return int(math.floor(share * n + 0.5))


def subgroup_sizes(particles: int, options: PSOGAOptions | None = None) -> dict[str, int]:
    """Sizes of every population and subgroup for a total of ``particles``.

    Returns a dict with n_pso, n_ga, S1, S2, S3, S3_1, S3_2, kick, unchanged, exchange
    (GA children replaced by PSO x GA children), boosted (children with boosted mutation).
    Every count is share * size rounded half-up; S3 takes what S1 and S2 leave; the
    "unchanged" part of S3 takes what the challenger and kick subsets leave.
    """
    o = options if options is not None else PSOGAOptions(particles=particles)
    n_pso = _round_count(o.pso_share, particles)
    n_pso = min(max(n_pso, 2), particles - 2)
    n_ga = particles - n_pso
    s1 = _round_count(o.s1_share, n_pso)
    s2 = min(_round_count(o.s2_share, n_pso), n_pso - s1)
    s3 = n_pso - s1 - s2
    c = _round_count(o.challenger_share, s3)
    k = min(_round_count(o.kick_share, s3), s3 - 2 * c)
    return dict(
        n_pso=n_pso, n_ga=n_ga, S1=s1, S2=s2, S3=s3, S3_1=c, S3_2=c, kick=k,
        unchanged=s3 - 2 * c - k,
        exchange=_round_count(o.exchange_share, n_ga),
        boosted=_round_count(o.boosted_share, n_ga),
    )


# --------------------------------------------------------------------------------------
# The optimiser
# --------------------------------------------------------------------------------------
class PSOGA(SteppingOptimizer):
    """Hybrid PSO + GA minimiser (paper Sec. 4.1).

    Parameters
    ----------
    problem : Problem
        Bounds ``lower``/``upper`` (d,) in physical units and ``evaluate``.
    options : PSOGAOptions
    seed : int
        Seed of the single PCG64 generator.
    evaluator : callable (N, d) -> result, optional
        Replaces ``problem.evaluate`` (e.g. a parallel backend). Must be row-wise: the
        result for a row may not depend on the other rows, so that any chunking gives the
        same optimisation.
    """

    ALGORITHM = "psoga"
    OPTIONS = PSOGAOptions

    def __init__(self, problem: Problem, options: PSOGAOptions | None = None, seed: int = 0,
                 evaluator: Callable[[np.ndarray], Any] | None = None):
        self._setup(problem, options, seed, evaluator)

        o = self.options
        self.sizes = subgroup_sizes(o.particles, o)
        self.n_pso, self.n_ga = self.sizes["n_pso"], self.sizes["n_ga"]
        if self.n_ga < 2:
            raise ValueError(f"PSOGAOptions.particles = {o.particles} leaves {self.n_ga} GA individuals; need >= 2")
        if o.elitism > self.n_ga:
            raise ValueError(f"PSOGAOptions.elitism = {o.elitism} exceeds the GA population ({self.n_ga})")
        self._build_index_sets()
        self.n_bits = self.d * o.bits_per_variable
        self.mutation_prob = o.mutation_prob if o.mutation_prob is not None else 1.0 / self.n_bits
        self.redraw_prob = o.challenger_redraw_prob if o.challenger_redraw_prob is not None else 1.0 / self.d
        self._bit_weights = 2.0 ** np.arange(o.bits_per_variable - 1, -1, -1)  # MSB first
        self._levels = float(2 ** o.bits_per_variable - 1)

        self.rng = np.random.Generator(np.random.PCG64(self.seed))
        self.pso_stall = 0
        self.ga_stall = 0
        self.challenge_age = 0  # 0: no challenge running

    # ---------------------------------------------------------------- index sets
    def _build_index_sets(self):
        """Subgroups fixed by index at init (paper Sec. 4.1): the swarm rows are laid out
        as [S1 | S2 | S3], and S3 as [S3,1 | S3,2 | kicked | unchanged]. Particles are
        initialised at random, so a fixed index split is an unbiased random split."""
        s = self.sizes
        i = 0
        self.idx_s1 = np.arange(i, i + s["S1"]); i += s["S1"]
        self.idx_s2 = np.arange(i, i + s["S2"]); i += s["S2"]
        self.idx_s3 = np.arange(i, self.n_pso)
        j = i
        self.idx_s31 = np.arange(j, j + s["S3_1"]); j += s["S3_1"]
        self.idx_s32 = np.arange(j, j + s["S3_2"]); j += s["S3_2"]
        self.idx_kick = np.arange(j, j + s["kick"]); j += s["kick"]
        self.idx_unchanged = np.arange(j, self.n_pso)

    # ---------------------------------------------------------------- coding
    def decode(self, bits: np.ndarray) -> np.ndarray:
        """GA genes (n, d*bits) uint8 -> unit-box positions (n, d), exact grid k/(2^B - 1)."""
        B = self.options.bits_per_variable
        b = bits.reshape(bits.shape[0], self.d, B)
        k = b @ self._bit_weights  # float64 dot is exact for B <= 32
        if self.options.gray_code:
            # Gray -> binary is a prefix XOR over the bits; on the integer it is
            # k ^= k >> 1, 2, 4, 8, 16 (5 vector ops instead of a pass over B bit planes)
            g = k.astype(np.uint64)
            shift = 1
            while shift < B:
                g ^= g >> np.uint64(shift)
                shift *= 2
            k = g.astype(np.float64)
        return k / self._levels

    def encode(self, u: np.ndarray) -> np.ndarray:
        """Unit-box positions (n, d) -> genes (n, d*bits), nearest grid level."""
        B = self.options.bits_per_variable
        k = np.rint(np.clip(u, 0.0, 1.0) * self._levels).astype(np.uint64)
        if self.options.gray_code:
            k = k ^ (k >> np.uint64(1))
        shifts = np.arange(B - 1, -1, -1, dtype=np.uint64)
        b = ((k[..., None] >> shifts) & np.uint64(1)).astype(np.uint8)
        return b.reshape(u.shape[0], self.d * B)

    # ---------------------------------------------------------------- helpers
    def _improved(self, new: float, old: float) -> bool:
        if not math.isfinite(old):
            return new < old
        return new < old - self.options.improvement_rtol * abs(old)

    def _row_info(self, info: dict, row: int) -> dict:
        return {k: json_scalar(v[row]) for k, v in info.items()}

    def _rand_coeff(self, n: int) -> np.ndarray:
        if self.options.random_coefficients == "per_dimension":
            return self.rng.random((n, self.d))
        return self.rng.random((n, 1))

    def _crossover(self, p1: np.ndarray, p2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Two children per pair of parents (rows of p1, p2; uint8 genes)."""
        o = self.options
        n, L = p1.shape
        if o.crossover == "uniform":
            mask = self.rng.random((n, L)) < 0.5
        else:
            pos = np.arange(L)
            if o.crossover == "single_point":
                cut = self.rng.integers(1, L, size=n)  # cut in [1, L-1]: both parents contribute
                mask = pos[None, :] < cut[:, None]
            else:  # two_point: genes in [a, b) swapped
                ab = np.sort(self.rng.integers(0, L + 1, size=(n, 2)), axis=1)
                mask = ~((pos[None, :] >= ab[:, :1]) & (pos[None, :] < ab[:, 1:]))
        if o.crossover_prob < 1.0:
            keep = self.rng.random(n) >= o.crossover_prob  # these pairs are copied unchanged
            mask[keep] = True
        c1 = np.where(mask, p1, p2)
        c2 = np.where(mask, p2, p1)
        return c1, c2

    def _mutate(self, genes: np.ndarray, prob: np.ndarray) -> np.ndarray:
        flips = self.rng.random(genes.shape) < prob[:, None]
        return genes ^ flips.astype(np.uint8)

    # ---------------------------------------------------------------- iteration 0
    def _initialize(self) -> IterationState:
        o = self.options
        t0 = time.perf_counter()
        rng_state = self.rng.bit_generator.state
        x = self.rng.random((self.n_pso, self.d))
        v = self.rng.uniform(-o.initial_velocity, o.initial_velocity, (self.n_pso, self.d))
        genes = self.rng.integers(0, 2, size=(self.n_ga, self.n_bits), dtype=np.uint8)
        gx = self.decode(genes)
        u = np.concatenate([x, gx])
        te = time.perf_counter()
        try:
            cost, info, nbad = self.evaluate_batch(self.to_physical(u))
        except BaseException:
            self.rng.bit_generator.state = rng_state
            raise
        t_eval = time.perf_counter() - te
        pc, gc = cost[:self.n_pso], cost[self.n_pso:]
        self.pso_x, self.pso_v, self.pso_cost = x, v, pc
        self.pbest_x, self.pbest_cost = x.copy(), pc.copy()
        self.ga_genes, self.ga_x, self.ga_cost = genes, gx, gc
        ip = int(np.argmin(pc)); ig = int(np.argmin(gc))
        self.pso_best_x, self.pso_best_cost = x[ip].copy(), float(pc[ip])
        self.ga_best_genes, self.ga_best_x, self.ga_best_cost = genes[ig].copy(), gx[ig].copy(), float(gc[ig])
        if self.ga_best_cost < self.pso_best_cost:
            row = self.n_pso + ig
            self.best_x, self.best_cost = gx[ig].copy(), self.ga_best_cost
        else:
            row = ip
            self.best_x, self.best_cost = x[ip].copy(), self.pso_best_cost
        self.best_info = self._row_info(info, row)
        self.ch_x = np.zeros((2, self.d)); self.ch_cost = np.full(2, np.inf)
        self.evaluations += u.shape[0]
        self.nonfinite += nbad
        self.iteration = 0
        self.initialized = True
        return self._finish_iteration(info, t0, t_eval)

    # ---------------------------------------------------------------- one iteration
    def step(self) -> IterationState:
        """Run one iteration (iteration 0 = initial evaluation) and return its state."""
        if not self.initialized:
            return self._initialize()
        rng_state = self.rng.bit_generator.state
        try:
            return self._step()
        except BaseException:
            # transactional: a failed batch leaves the optimiser as it was
            self.rng.bit_generator.state = rng_state
            raise

    def _step(self) -> IterationState:
        o = self.options
        t0 = time.perf_counter()
        d, n_pso, n_ga = self.d, self.n_pso, self.n_ga

        # ---- PSO move (uses bests recorded up to the previous iteration)
        new_challenge = self.challenge_age == 0 and self.pso_stall >= o.pso_stall_iterations
        if new_challenge:
            ch_x = np.repeat(self.best_x[None, :], 2, axis=0)
            redraw = self.rng.random((2, d)) < self.redraw_prob
            force = self.rng.integers(0, d, size=2)  # at least one coordinate per challenger
            redraw[np.arange(2), force] = True
            ch_x = np.where(redraw, self.rng.random((2, d)), ch_x)
        else:
            ch_x = self.ch_x
        challenge_on = new_challenge or self.challenge_age > 0

        leader = np.empty((n_pso, d))
        leader[self.idx_s1] = self.ga_best_x
        leader[self.idx_s2] = self.pso_best_x
        leader[self.idx_s3] = self.best_x
        if challenge_on:
            leader[self.idx_s31] = ch_x[0]
            leader[self.idx_s32] = ch_x[1]
        x, v = self.pso_x, self.pso_v
        r1, r2, r3 = self._rand_coeff(n_pso), self._rand_coeff(n_pso), self._rand_coeff(n_pso)
        v = r1 * o.inertia * v + r2 * o.cognitive * (self.pbest_x - x) + r3 * o.social * (leader - x)
        if new_challenge and self.idx_kick.size:
            v[self.idx_kick] += self.rng.normal(0.0, o.kick_sigma, (self.idx_kick.size, d))
        if o.velocity_clamp is not None:
            np.clip(v, -o.velocity_clamp, o.velocity_clamp, out=v)
        x = x + v
        x, v = self._apply_bounds(x, v)

        # ---- GA generation
        genes_children = self._ga_children()
        gx = self.decode(genes_children)

        # ---- one batch: [PSO | challengers (if new) | GA children]
        parts = [x, ch_x] if new_challenge else [x]
        parts.append(gx)
        u = np.concatenate(parts)
        te = time.perf_counter()
        cost, info, nbad = self.evaluate_batch(self.to_physical(u))
        t_eval = time.perf_counter() - te
        pc = cost[:n_pso]
        off = n_pso + (2 if new_challenge else 0)
        chc = cost[n_pso:off]
        gc = cost[off:]

        # ---- commit PSO
        best_before = self.best_cost
        improved = pc < self.pbest_cost
        pbest_x = np.where(improved[:, None], x, self.pbest_x)
        pbest_cost = np.where(improved, pc, self.pbest_cost)
        self.pso_x, self.pso_v, self.pso_cost = x, v, pc
        self.pbest_x, self.pbest_cost = pbest_x, pbest_cost
        cand_rows = [int(np.argmin(pc))]
        cand_cost = [float(pc[cand_rows[0]])]
        cand_x = [x[cand_rows[0]]]
        if new_challenge:
            self.ch_x, self.ch_cost = ch_x.copy(), chc.copy()
            k = int(np.argmin(chc))
            cand_rows.append(n_pso + k); cand_cost.append(float(chc[k])); cand_x.append(ch_x[k])
        # swarm best (particles and challengers)
        j = int(np.argmin(cand_cost))
        old_pso_best = self.pso_best_cost
        if cand_cost[j] < self.pso_best_cost:
            self.pso_best_cost, self.pso_best_x = cand_cost[j], cand_x[j].copy()
        self.pso_stall = 0 if self._improved(self.pso_best_cost, old_pso_best) else self.pso_stall + 1
        pso_row = cand_rows[j]

        # challenge bookkeeping: each challenger moves to the best point its followers found
        if challenge_on:
            for kk, idx in enumerate((self.idx_s31, self.idx_s32)):
                if idx.size:
                    m = int(np.argmin(pc[idx]))
                    if pc[idx][m] < self.ch_cost[kk]:
                        self.ch_cost[kk] = float(pc[idx][m]); self.ch_x[kk] = x[idx][m]
            if min(self.ch_cost) < best_before:
                self.challenge_age = 0  # promoted: it is now the overall best, i.e. the leader
            else:
                self.challenge_age += 1
                if self.challenge_age >= o.challenger_lifespan:
                    self.challenge_age = 0  # retired: followers return to the leader
            if new_challenge:
                self.pso_stall = 0  # stall counted afresh after a challenge starts

        # ---- commit GA (elitism: best old individuals replace worst children if better)
        old_genes, old_cost, old_x = self.ga_genes, self.ga_cost, self.ga_x
        genes_new, gx_new, gc_new = genes_children, gx, gc.copy()
        child_rows = off + np.arange(n_ga)
        if o.elitism:
            e = o.elitism
            elite = np.argsort(old_cost, kind="stable")[:e]
            worst = np.argsort(-gc_new, kind="stable")[:e]
            take = old_cost[elite] < gc_new[worst]
            elite, worst = elite[take], worst[take]
            genes_new = genes_new.copy(); gx_new = gx_new.copy()
            genes_new[worst] = old_genes[elite]; gx_new[worst] = old_x[elite]; gc_new[worst] = old_cost[elite]
            child_rows = child_rows.copy(); child_rows[worst] = -1  # no info row for elites
        self.ga_genes, self.ga_x, self.ga_cost = genes_new, gx_new, gc_new
        ig = int(np.argmin(gc_new))
        old_ga_best = self.ga_best_cost
        if gc_new[ig] < self.ga_best_cost:
            self.ga_best_cost = float(gc_new[ig])
            self.ga_best_genes, self.ga_best_x = genes_new[ig].copy(), gx_new[ig].copy()
        self.ga_stall = 0 if self._improved(self.ga_best_cost, old_ga_best) else self.ga_stall + 1

        # ---- overall best (the leader of S3)
        if self.pso_best_cost < self.best_cost and self.pso_best_cost <= self.ga_best_cost:
            self.best_cost, self.best_x = self.pso_best_cost, self.pso_best_x.copy()
            self.best_info = self._row_info(info, pso_row)
        if self.ga_best_cost < self.best_cost:
            self.best_cost, self.best_x = self.ga_best_cost, self.ga_best_x.copy()
            self.best_info = self._row_info(info, int(child_rows[ig])) if child_rows[ig] >= 0 else self.best_info

        self.evaluations += u.shape[0]
        self.nonfinite += nbad
        self.iteration += 1
        return self._finish_iteration(info, t0, t_eval)

    def _apply_bounds(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mode = self.options.bounds
        low, high = x < 0.0, x > 1.0
        out = low | high
        if not out.any():
            return x, v
        if mode == "clip":
            x = np.clip(x, 0.0, 1.0)
            v = np.where(out, 0.0, v)
        elif mode == "reflect":
            # mirror (repeatedly, for large steps) via a triangle wave of period 2
            y = np.mod(x, 2.0)
            x = np.where(y > 1.0, 2.0 - y, y)
            v = np.where(out, -v, v)
        else:  # random
            x = np.where(out, self.rng.random(x.shape), x)
            v = np.where(out, 0.0, v)
        return x, v

    def _ga_children(self) -> np.ndarray:
        """Selection, crossover, mutation, then the PSO x GA exchange (paper Sec. 4.1)."""
        o = self.options
        n = self.n_ga
        n_pairs = (n + 1) // 2
        # tournament with replacement: each parent = best of `tournament_size` random picks
        picks = self.rng.integers(0, n, size=(2 * n_pairs, o.tournament_size))
        winners = picks[np.arange(2 * n_pairs), np.argmin(self.ga_cost[picks], axis=1)]
        p = self.ga_genes[winners]
        c1, c2 = self._crossover(p[0::2], p[1::2])
        children = np.empty((2 * n_pairs, self.n_bits), dtype=np.uint8)
        children[0::2], children[1::2] = c1, c2
        children = children[:n]
        prob = np.full(n, self.mutation_prob)
        if self.ga_stall >= o.ga_stall_iterations and self.sizes["boosted"]:
            boosted = self.rng.choice(n, size=self.sizes["boosted"], replace=False)
            prob[boosted] = min(1.0, o.boosted_factor * self.mutation_prob)
        children = self._mutate(children, prob)
        n_x = self.sizes["exchange"]
        if n_x and self.pso_best_cost < self.ga_best_cost:
            pso_genes = self.encode(self.pso_best_x[None, :])
            m = (n_x + 1) // 2
            a = np.repeat(pso_genes, m, axis=0)
            b = np.repeat(self.ga_best_genes[None, :], m, axis=0)
            x1, x2 = self._crossover(a, b)
            ex = np.empty((2 * m, self.n_bits), dtype=np.uint8)
            ex[0::2], ex[1::2] = x1, x2
            ex = self._mutate(ex[:n_x], np.full(n_x, self.mutation_prob))
            children[n - n_x:] = ex  # children come in random order: replace the last n_x
        return children

    # ---------------------------------------------------------------- bookkeeping
    def _finish_iteration(self, info: dict, t0: float, t_eval: float) -> IterationState:
        pop_cost = np.concatenate([self.pso_cost, self.ga_cost])
        feas = self._feasible_share(info)
        dt = time.perf_counter() - t0
        self.wall_s += dt
        rec = dict(
            iteration=self.iteration, evaluations=self.evaluations, best_cost=self.best_cost,
            pso_best_cost=self.pso_best_cost, ga_best_cost=self.ga_best_cost,
            mean_cost=float(np.mean(pop_cost)), median_cost=float(np.median(pop_cost)),
            feasible_share=feas, nonfinite=self.nonfinite,
            challengers_active=self.challenge_age > 0,
            wall_s=self.wall_s, eval_wall_s=t_eval,
        )
        if "lambda" in self.best_info:
            rec["best_lambda"] = self.best_info["lambda"]
        self.history.append(rec)
        ch = self.to_physical(self.ch_x) if self.challenge_age > 0 else None
        st = IterationState(
            iteration=self.iteration, evaluations=self.evaluations,
            best_x=self.to_physical(self.best_x), best_cost=self.best_cost,
            best_info=dict(self.best_info), mean_cost=rec["mean_cost"],
            median_cost=rec["median_cost"], feasible_share=feas, nonfinite=self.nonfinite,
            populations={
                "pso": Population(self.pso_x.copy(), self.to_physical(self.pso_x), self.pso_cost.copy()),
                "ga": Population(self.ga_x.copy(), self.to_physical(self.ga_x), self.ga_cost.copy()),
            },
            wall_s=self.wall_s, iteration_wall_s=dt, eval_wall_s=t_eval,
            extras=dict(pso_best_cost=self.pso_best_cost, ga_best_cost=self.ga_best_cost,
                        challengers_active=self.challenge_age > 0, challenger_x=ch,
                        pso_stall=self.pso_stall, ga_stall=self.ga_stall),
        )
        self._last_state = st
        return st

    # ---------------------------------------------------------------- checkpoints
    _ARRAYS = ("pso_x", "pso_v", "pso_cost", "pbest_x", "pbest_cost", "ga_genes", "ga_x",
               "ga_cost", "ga_best_genes", "ga_best_x", "pso_best_x", "best_x", "ch_x", "ch_cost")
    _SCALARS = ("iteration", "evaluations", "nonfinite", "wall_s", "pso_stall", "ga_stall",
                "challenge_age", "pso_best_cost", "ga_best_cost", "best_cost")

    def _checkpoint_state(self) -> tuple[dict, dict]:
        """Arrays under their attribute names; the PCG64 state, counters, bests, best_info and
        history in the JSON header."""
        meta = dict(rng=self.rng.bit_generator.state, best_info=self.best_info, history=self.history,
                    **{k: getattr(self, k) for k in self._SCALARS})
        return meta, {k: getattr(self, k) for k in self._ARRAYS}

    def _restore(self, meta: dict, arrays: dict, path) -> None:
        missing = [k for k in self._ARRAYS if k not in arrays]
        if missing:
            raise ValueError(f"checkpoint path = {str(path)!r} lacks the PSOGA arrays {missing}")
        for k in self._ARRAYS:
            setattr(self, k, arrays[k])
        for k in self._SCALARS:
            setattr(self, k, meta[k])
        self.best_info = meta["best_info"]
        self.history = meta["history"]
        self.rng.bit_generator.state = meta["rng"]
