"""``ergoskel tune``: PID gains that track torque best in the worst case, within safe margins.

Over every trial x assist level (default: the bundled lifts at 25, 50, 75 and
100 %), the search minimises the worst tracking RMSE (command torque minus
delivered torque, per side) subject to, for every candidate:

* the linearised loop (:mod:`ergoskel_lab.loop`) closed-loop stable with a
  phase margin >= 45 deg and a gain margin >= 6 dB at each bag's sample rate
  (the linear loop does not depend on the assist level, so this holds at
  every assist);
* on every run, zero supervisor trips and none of the safety proof's
  violations (:func:`ergoskel_safety_proof.fault_sweep.violations`: current and
  rate limits, no flexing current while upright);
* at every assist level, a worst-case RMSE no higher than the starting gains'
  (when those are themselves feasible): the tuned gains are never worse.

Method, in log10 of each gain: an honest grid over (Kp, Ki) first (margins
are checked before anything runs, so unstable corners cost nothing), then
Nelder-Mead (scipy.optimize, deterministic) from the best feasible grid
point, over (Kp, Ki) or, with ``derivative``, (Kp, Ki, Kd, tau_d), for at most
``max_evals`` evaluations; infeasible points score a penalty above every
feasible one. Gains are rounded to 4 significant digits before they run,
so the written file holds exactly the gains measured. ``schedule`` then
repeats the Nelder-Mead per assist level, from the overall optimum, for a
gain schedule over assist.

Every run is a closed loop in memory (``graph.run``, no output bag), sent
through :class:`ergoskel_runtime.sweep.Runner`: each evaluation's runs go out
together, on the local pool or a Dask cluster.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from ergoskel_common.outputs import atomic_dir
from ergoskel_runtime.config import params_yaml
from ergoskel_runtime.graph import GraphParams, run
from ergoskel_runtime.replay import at_bag_rate
from ergoskel_runtime.report import pyplot, summarize
from ergoskel_runtime.sweep import Runner, trial_inputs
from ergoskel_safety_proof.fault_sweep import violations

from .loop import Margins, margins

ASSISTS = (25.0, 50.0, 75.0, 100.0)
MAX_ASSISTS = 8  # each level is a run per trial per candidate
MIN_PHASE_DEG = 45.0
MIN_GAIN_DB = 6.0
# Search box, log10 of each gain, inside PidParams' ranges.
BOUNDS = {'kp': (-2.0, 0.0), 'ki': (0.5, 3.0), 'kd': (-6.0, -2.0),
          'derivative_filter_tau_s': (-4.0, -1.0)}
SIMPLEX_STEP = 0.15   # decades: the first Nelder-Mead simplex around its start


@dataclasses.dataclass(frozen=True)
class RunScore:
    """One trial at one assist level, run with one gain set."""

    bag: str
    assist_percent: float
    tracking_rmse_nm: float
    tracking_max_abs_error_nm: float
    peak_current_a: float
    trips: int
    violations: tuple[str, ...]


def score_run(task: tuple[Path, float, GraphParams]) -> RunScore:
    """The closed loop over one trial at one assist level, in memory; what the search needs."""
    bag, assist, params = task
    inputs, dt_s = trial_inputs(bag)
    p = at_bag_rate(params, bag, dt_s).updated('required_torque', {'assist_percent': assist})
    sig = run(inputs, p)
    s = summarize(sig, p)
    return RunScore(bag.name, assist, s['tracking_rmse_nm'], s['tracking_max_abs_error_nm'],
                    s['peak_current_a'], s['safety']['trips'],
                    tuple(violations(sig, inputs, (), p)))


@dataclasses.dataclass
class Candidate:
    gains: dict                      # PidParams field -> value
    margins: list[Margins]           # one per distinct sample period of the bags
    runs: list[RunScore]             # empty when the margins already fail

    @property
    def margins_met(self) -> bool:
        return all(m.meets(MIN_PHASE_DEG, MIN_GAIN_DB) for m in self.margins)

    @property
    def safe(self) -> bool:
        return self.margins_met and bool(self.runs) and not any(
            r.trips or r.violations for r in self.runs)

    def worst_by_assist(self) -> dict[float, float]:
        out: dict[float, float] = {}
        for r in self.runs:
            out[r.assist_percent] = max(out.get(r.assist_percent, 0.0), r.tracking_rmse_nm)
        return out

    @property
    def worst_rmse_nm(self) -> float:
        return max((r.tracking_rmse_nm for r in self.runs), default=math.inf)

    def as_dict(self) -> dict:
        # JSON has no infinity: a margin with no crossover is written as null.
        ms = [{k: (v if math.isfinite(v) else None) for k, v in dataclasses.asdict(m).items()}
              for m in self.margins]
        return {'gains': self.gains, 'margins': ms,
                'margins_met': self.margins_met, 'safe': self.safe,
                'worst_rmse_nm': self.worst_rmse_nm if self.runs else None,
                'worst_rmse_by_assist_nm': {f'{a:g}': v for a, v in
                                            self.worst_by_assist().items()},
                'runs': [dataclasses.asdict(r) for r in self.runs]}


def _round(x: float) -> float:
    return float(f'{x:.4g}')


class Search:
    """Evaluates gain sets over the trials x assists; remembers every one it ran."""

    def __init__(self, runner: Runner, bags: Sequence[Path], assists: Sequence[float],
                 params: GraphParams) -> None:
        self.runner, self.bags, self.assists, self.params = runner, list(bags), assists, params
        self.periods = sorted({trial_inputs(b)[1] for b in self.bags})
        self.seen: dict[tuple, Candidate] = {}
        self.runs = 0

    def with_gains(self, gains: dict) -> GraphParams:
        return self.params.updated('pid', gains)

    def evaluate(self, gain_sets: Sequence[dict], assists: Sequence[float] | None = None
                 ) -> list[Candidate]:
        """Each gain set's margins, then (for those that meet them) its runs, all sent at once."""
        assists = tuple(self.assists if assists is None else assists)
        keys = [(tuple(sorted(g.items())), assists) for g in gain_sets]
        todo = {}
        for key, g in zip(keys, gain_sets):
            if key in self.seen or key in todo:
                continue
            p = self.with_gains(g)
            ms = [margins(q.pid, q.motor) for q in (p.with_sample_period(dt) for dt in
                                                       self.periods)]
            todo[key] = Candidate(dict(g), ms, [])
        tasks, owners = [], []
        for key, c in todo.items():
            if c.margins_met:
                p = self.with_gains(c.gains)
                for bag in self.bags:
                    for a in key[1]:
                        tasks.append((bag, a, p))
                        owners.append(key)
        for key, r in zip(owners, self.runner.map(score_run, tasks)):
            todo[key].runs.append(r)
        self.runs += len(tasks)
        self.seen.update(todo)
        return [self.seen[k] for k in keys]


def _score(c: Candidate, ceiling: dict[float, float] | None) -> float:
    """What Nelder-Mead minimises: the worst RMSE if feasible, a penalty above all else if not."""
    if not c.margins_met:
        shortfall = sum(max(0.0, MIN_PHASE_DEG - min(m.phase_margin_deg, 1e3)) / 45.0
                        + max(0.0, MIN_GAIN_DB - max(m.gain_margin_db, -60.0)) / 6.0
                        + max(0.0, m.largest_pole - 0.999) for m in c.margins)
        return 1e3 + shortfall
    if not c.safe:
        return 1e2 + sum(r.trips + len(r.violations) for r in c.runs)
    if ceiling:
        worse = max(c.worst_by_assist()[a] - ceiling[a] for a in ceiling)
        if worse > 0.0:
            return 10.0 + worse
    return c.worst_rmse_nm


def feasible(c: Candidate, ceiling: dict[float, float] | None) -> bool:
    return c.safe and (not ceiling or all(c.worst_by_assist()[a] <= ceiling[a] for a in ceiling))


def _nelder_mead(search: Search, start: dict, names: Sequence[str], max_evals: int,
                 assists: Sequence[float], ceiling: dict | None) -> list[Candidate]:
    """Nelder-Mead in log10 of ``names`` from ``start``; every candidate it tried."""
    tried = []
    fixed = {k: v for k, v in start.items() if k not in names}

    def gains(x):
        return {**fixed, **{n: _round(10.0 ** v) for n, v in zip(names, x)}}

    def f(x):
        c = search.evaluate([gains(x)], assists)[0]
        tried.append(c)
        return _score(c, ceiling)

    x0 = np.array([math.log10(max(start[n], 10.0 ** BOUNDS[n][0])) for n in names])
    simplex = [x0] + [x0 + SIMPLEX_STEP * np.eye(len(names))[i] for i in range(len(names))]
    lo = np.array([BOUNDS[n][0] for n in names])
    hi = np.array([BOUNDS[n][1] for n in names])
    simplex = np.clip(simplex, lo, hi)
    minimize(f, x0, method='Nelder-Mead', bounds=list(zip(lo, hi)),
             options={'maxfev': max_evals, 'initial_simplex': simplex,
                      'xatol': 1e-3, 'fatol': 1e-5})
    return tried


def _best(cands: Sequence[Candidate], ceiling: dict | None, fallback: Candidate) -> Candidate:
    ok = [c for c in cands if feasible(c, ceiling)]
    return min(ok, key=lambda c: c.worst_rmse_nm) if ok else fallback


@dataclasses.dataclass
class TuneResult:
    before: Candidate
    tuned: Candidate
    schedule: dict[float, Candidate]      # assist -> its own gains (empty unless asked)
    grid: list[Candidate]            # grid_size x grid_size gain sets over (kp, ki)
    grid_size: int
    tried: list[Candidate]
    runs: int
    seconds: float
    where: str
    files: list[str]


def tune(bags: Sequence[str | Path], out_dir: str | Path, params: GraphParams | None = None,
         assists: Sequence[float] = ASSISTS, derivative: bool = False, schedule: bool = False,
         grid: int = 6, max_evals: int = 40, jobs: int | None = None,
         scheduler: str | None = None) -> TuneResult:
    """Search the PID gains; write tuned.yaml (and tuned_assist_<a>.yaml), tune.md, .json, PNGs.

    ``out_dir`` must not exist (:func:`ergoskel_common.outputs.check_new`); it is written whole or not at all.
    """
    params = params or GraphParams()
    bags = [Path(b).absolute() for b in bags]
    if not bags:
        raise ValueError('tune: no trial bags given')
    if grid < 2 or max_evals < 0:
        raise ValueError(f'tune: grid {grid} (at least 2) and max_evals {max_evals} (at least 0)')
    if not 1 <= len(set(assists)) == len(assists) <= MAX_ASSISTS:
        raise ValueError(f'tune: --assist takes 1 to {MAX_ASSISTS} different levels, not '
                         f'{len(assists)} ({len(set(assists))} different)')
    names = ['kp', 'ki'] + (['kd', 'derivative_filter_tau_s'] if derivative else [])
    t0 = time.perf_counter()
    with atomic_dir(Path(out_dir)) as tmp, Runner(jobs, scheduler, 'tune') as runner:
        search = Search(runner, bags, tuple(assists), params)
        start = {n: getattr(params.pid, n) for n in names}
        before = search.evaluate([start])[0]
        ceiling = before.worst_by_assist() if before.safe else None
        axes = [np.logspace(*BOUNDS[n], grid) for n in ('kp', 'ki')]
        grid_sets = [{**start, 'kp': _round(kp), 'ki': _round(ki)}
                     for kp in axes[0] for ki in axes[1]]
        grid_c = search.evaluate(grid_sets)
        seed = _best([before, *grid_c], ceiling, before)
        tried = _nelder_mead(search, seed.gains, names, max_evals, tuple(assists), ceiling)
        tuned = _best([before, *grid_c, *tried], ceiling, before)
        if not tuned.safe:
            raise ValueError(
                f'tune: no gain set tried met the margins with zero trips and breaches on '
                f'every run (the starting gains: {before.worst_rmse_nm:.3g} N.m worst RMSE, '
                f'{sum(x.trips for x in before.runs)} trip(s)); nothing written')
        sched = {}
        if schedule:
            for a in assists:
                one = {a: ceiling[a]} if ceiling else None
                own = _nelder_mead(search, tuned.gains, names, max_evals, (a,), one)
                at_a = search.evaluate([tuned.gains], (a,))[0]
                sched[a] = _best([at_a, *own], one, at_a)
                tried += own
        seconds = time.perf_counter() - t0
        result = TuneResult(before, tuned, sched, grid_c, grid, tried, search.runs, seconds,
                            runner.where, [])
        result.files = _write(tmp, result, search, names)
    return result


def _yaml(search: Search, gains: dict, what: str) -> str:
    return params_yaml(search.with_gains(gains), f'Made by `ergoskel tune` ({what})')


def _write(out: Path, r: TuneResult, search: Search, names: Sequence[str]) -> list[str]:
    files = ['tuned.yaml']
    (out / 'tuned.yaml').write_text(_yaml(search, r.tuned.gains, 'one gain set, every assist'))
    for a, c in r.schedule.items():
        name = f'tuned_assist_{a:g}.yaml'
        (out / name).write_text(_yaml(search, c.gains, f'the gains for {a:g} % assist'))
        files.append(name)
    pngs = _figures(out, r, search)
    (out / 'tune.md').write_text(_report(r, search, names, files, pngs))
    doc = {'method': 'grid over (kp, ki), then Nelder-Mead in log10 gains',
           'constraints': {'min_phase_margin_deg': MIN_PHASE_DEG,
                           'min_gain_margin_db': MIN_GAIN_DB, 'trips': 0, 'violations': 0,
                           'no_worse_than_before_at_any_assist': True},
           'bags': [b.name for b in search.bags], 'assists': list(search.assists),
           'searched': list(names), 'runs': r.runs, 'seconds': r.seconds, 'where': r.where,
           'before': r.before.as_dict(), 'tuned': r.tuned.as_dict(),
           'schedule': {f'{a:g}': c.as_dict() for a, c in r.schedule.items()},
           'evaluated': [{'gains': c.gains, 'margins_met': c.margins_met, 'safe': c.safe,
                          'worst_rmse_nm': c.worst_rmse_nm if c.runs else None}
                         for c in search.seen.values()]}
    (out / 'tune.json').write_text(json.dumps(doc, indent=2) + '\n')
    return files + ['tune.md', 'tune.json'] + pngs


def _fmt_gains(g: dict) -> str:
    return ', '.join(f'{k} {v:.4g}' for k, v in g.items())


def _report(r: TuneResult, search: Search, names, files, pngs) -> str:
    b, t = r.before, r.tuned
    lines = [
        '# PID gains tuned', '',
        f'Trials: {", ".join(x.name for x in search.bags)}; assist '
        f'{", ".join(f"{a:g}" for a in search.assists)} %. Searched: {", ".join(names)} '
        f'(log10), a {r.grid_size}x{r.grid_size} grid over kp and ki, then Nelder-Mead.'
        f' {len(search.seen)} gain sets, {r.runs} closed-loop '
        f'runs, {r.seconds:.0f} s on {r.where}.', '',
        f'Constraints on every candidate: phase margin >= {MIN_PHASE_DEG:g} deg and gain '
        f'margin >= {MIN_GAIN_DB:g} dB on the linearised loop (the same at every assist: '
        'the loop gain does not depend on it), zero supervisor trips and zero limit '
        'breaches on every run, and no assist level worse than before.', '',
        '| gains | kp A/(N.m) | ki A/(N.m.s) | kd A.s/(N.m) | tau_d s | gain margin dB '
        '| phase margin deg | slowest closed-loop pole abs(z) |',
        '| --- | --- | --- | --- | --- | --- | --- | --- |']
    rows = [('before', b), ('tuned', t)] + [(f'{a:g} % (schedule)', c)
                                           for a, c in r.schedule.items()]
    for label, c in rows:
        p = search.with_gains(c.gains).pid
        m = c.margins[0]
        lines.append(f'| {label} | {p.kp:.4g} | {p.ki:.4g} | {p.kd:.4g} | '
                     f'{p.derivative_filter_tau_s:.4g} | {m.gain_margin_db:.2f} | '
                     f'{m.phase_margin_deg:.1f} | {m.largest_pole:.3f} |')
    lines += ['', 'Worst tracking RMSE over the trials, per assist level:', '',
              '| assist % | before N.m | tuned N.m | change % | tuned max error N.m | '
              'tuned trips | tuned breaches |' + (' schedule N.m |' if r.schedule else ''),
              '| --- | --- | --- | --- | --- | --- | --- |' + (' --- |' if r.schedule else '')]
    wb, wt = b.worst_by_assist(), t.worst_by_assist()
    for a in search.assists:
        at = [x for x in t.runs if x.assist_percent == a]
        row = (f'| {a:g} | {wb[a]:.4f} | {wt[a]:.4f} | {100 * (wt[a] / wb[a] - 1):+.1f} | '
               f'{max(x.tracking_max_abs_error_nm for x in at):.3f} | '
               f'{sum(x.trips for x in at)} | {sum(len(x.violations) for x in at)} |')
        if r.schedule:
            row += f' {r.schedule[a].worst_rmse_nm:.4f} |'
        lines.append(row)
    lines += ['', f'Files: {", ".join(files)}. Load them as the nodes do: '
              '`ros2 run ergoskel_control pid --ros-args --params-file tuned.yaml` '
              '(or `ros2 launch ergoskel_bringup ergoskel.launch.py` with this file, or '
              '`ergoskel replay BAG --params tuned.yaml`).', '']
    lines += [f'![{p}]({p})' for p in pngs]
    return '\n'.join(lines) + '\n'


def _figures(out: Path, r: TuneResult, search: Search) -> list[str]:
    plt = pyplot()
    from matplotlib.colors import LogNorm   # after pyplot() has chosen the Agg backend
    names = []

    def save(fig, name):
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        names.append(name)

    assists = list(search.assists)
    x = np.arange(len(assists))
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    bars = [('before', r.before.worst_by_assist()), ('tuned', r.tuned.worst_by_assist())]
    if r.schedule:
        bars.append(('schedule', {a: c.worst_rmse_nm for a, c in r.schedule.items()}))
    w = 0.8 / len(bars)
    for j, (label, by) in enumerate(bars):
        ax.bar(x + (j - (len(bars) - 1) / 2) * w, [by[a] for a in assists], w, label=label)
    ax.set_xticks(x, [f'{a:g} %' for a in assists])
    ax.set(ylabel='worst tracking RMSE [N.m]', title='Tracking error by assist, before and after')
    ax.legend(fontsize=8)
    save(fig, 'rmse_by_assist.png')

    fig, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    cands = list(search.seen.values())
    bad = [c for c in cands if not c.margins_met]
    unsafe = [c for c in cands if c.margins_met and not c.safe]
    good = [c for c in cands if c.safe and len(c.runs) == len(search.bags) * len(assists)]
    ax.scatter([c.gains['kp'] for c in bad], [c.gains['ki'] for c in bad], marker='x',
               c='0.6', label='margins not met')
    if unsafe:
        ax.scatter([c.gains['kp'] for c in unsafe], [c.gains['ki'] for c in unsafe],
                   marker='^', c='tab:red', label='trips or breaches')
    sc = ax.scatter([c.gains['kp'] for c in good], [c.gains['ki'] for c in good],
                    c=[c.worst_rmse_nm for c in good], cmap='viridis', s=25,
                    norm=LogNorm())
    fig.colorbar(sc, ax=ax, label='worst tracking RMSE [N.m]')
    for c, mark, label in ((r.before, 'o', 'before'), (r.tuned, '*', 'tuned')):
        ax.scatter([c.gains['kp']], [c.gains['ki']], marker=mark, s=160, facecolors='none',
                   edgecolors='k', label=label)
    ax.set(xscale='log', yscale='log', xlabel='kp [A/(N.m)]', ylabel='ki [A/(N.m.s)]',
           title='Gain sets tried')
    ax.legend(fontsize=8)
    save(fig, 'search.png')

    # The before gains' worst run, again with the tuned gains: the error over time.
    worst = max(r.before.runs, key=lambda x: x.tracking_rmse_nm)
    bag = next(b for b in search.bags if b.name == worst.bag)
    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    inputs, dt_s = trial_inputs(bag)
    for label, c in (('before', r.before), ('tuned', r.tuned)):
        p = at_bag_rate(search.with_gains(c.gains), bag, dt_s).updated(
            'required_torque', {'assist_percent': worst.assist_percent})
        sig = run(inputs, p)
        t = (sig['stamp_ns'] - sig['stamp_ns'][0]) * 1e-9
        ax.plot(t, sig['command_torque_nm'] - sig['joint_torque_nm'], lw=0.8, label=label)
    ax.set(xlabel='time [s]', ylabel='torque error tau* - tau [N.m]',
           title=f'Torque error, {worst.bag} at {worst.assist_percent:g} % (the worst case '
                 'before)')
    ax.legend(fontsize=8)
    save(fig, 'error_worst_case.png')
    return names
