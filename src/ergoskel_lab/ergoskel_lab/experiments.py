"""``ergoskel experiments``: the seed's simulation experiments, rerun (seed §4.2, Figures 27-32).

Every lift bag at 25, 50, 75 and 100 % assist, under each model of tau_1
(:data:`MODELS`: the seed's static formula with its fixed load, and the
dynamic model with the load from the insole), through the same graph as
``ergoskel replay`` (in one process, nothing else changed), into a table of
peak required and delivered torque, tracking RMSE and largest error, peak
current and BCF reduction, and figures laid out like the seed's, per model:

* ``posture_<bag>_<model>.png``: torque, torque error, current and speed at
  100 % (Figures 27-28);
* ``required_torque_by_posture_<model>.png`` (Figure 29);
* ``rmse_by_posture_<model>.png``: tracking RMSE per posture and assist (Figure 30);
* ``torque_by_assist_<model>.png`` and ``error_by_assist_<model>.png`` on the
  first bag (Figures 31-32).
"""

from __future__ import annotations

import dataclasses
import io
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ergoskel_common.outputs import atomic_dir, check_new
from ergoskel_estimation.required_torque import SEED_MODEL
from ergoskel_runtime.graph import GraphParams, run
from ergoskel_runtime.replay import at_bag_rate
from ergoskel_runtime.report import png_bytes, pyplot, save_png, strict_numbers, summarize, \
    time_s, torque_figure
from ergoskel_runtime.sweep import Runner, trial_inputs

ASSISTS = (25.0, 50.0, 75.0, 100.0)
MODELS = {'static': SEED_MODEL, 'dynamic': {'model': 'dynamic', 'load_mode': 'estimated'}}
# What the figures draw (:func:`_figures`): all a run sends back besides its row.
DRAWN = ('stamp_ns', 'body_torque_nm', 'spring_torque_nm', 'command_torque_nm',
         'joint_torque_nm', 'current_a', 'current_cmd_a', 'motor_speed_rad_s', 'safety_state')


@dataclasses.dataclass(frozen=True)
class Row:
    bag: str
    model: str
    assist_percent: float
    peak_required_torque_nm: float
    peak_command_torque_nm: float
    peak_measured_torque_nm: float
    tracking_rmse_nm: float
    tracking_max_abs_error_nm: float
    peak_current_a: float
    peak_bcf_unassisted_n: float
    peak_bcf_assisted_n: float
    peak_bcf_reduction_percent: float
    trips: int


def run_one(task: tuple[Path, str, float, GraphParams]) -> tuple[Row, dict, dict]:
    """One bag under one model (:data:`MODELS`) at one assist level: its row, the row as
    strict JSON (null and the reason where a number is NaN), and the signals the figures
    draw."""
    bag, model, assist, params = task
    inputs, dt_s = trial_inputs(bag)
    p = at_bag_rate(params, bag, dt_s).updated(
        'required_torque', {**MODELS[model], 'assist_percent': assist})
    sig = run(inputs, p)
    s = summarize(sig, p)
    row = Row(bag.name, model, assist, *(s[f.name] for f in dataclasses.fields(Row)[3:-1]),
              s['safety']['trips'])
    return row, strict_numbers(dataclasses.asdict(row), sig), {k: sig[k] for k in DRAWN}


def _by_posture(runs: dict[str, dict], model: str, buf: io.BytesIO) -> None:
    """Figure 29: tau_1 of every bag at 100 %."""
    fig, ax = pyplot().subplots(figsize=(9, 4), constrained_layout=True)
    for bag, sigs in runs.items():
        ax.plot(time_s(sigs[100.0]), sigs[100.0]['body_torque_nm'], lw=1, label=bag)
    ax.set(xlabel='time [s]', ylabel='required torque tau_1 [N.m]',
           title=f'Torque requirement by posture, {model} model (cf. seed Figure 29)')
    ax.legend(fontsize=8)
    save_png(fig, buf)


def _rmse(rmse_nm: dict[str, list[float]], buf: io.BytesIO) -> None:
    """Figure 30: tracking RMSE per bag (bars) and assist level (one colour each)."""
    fig, ax = pyplot().subplots(figsize=(9, 4), constrained_layout=True)
    bags = list(rmse_nm)
    width = 0.8 / len(ASSISTS)
    for j, a in enumerate(ASSISTS):
        ax.bar(np.arange(len(bags)) + (j - 1.5) * width, [rmse_nm[b][j] for b in bags], width,
               label=f'{a:.0f} %')
    ax.set_xticks(np.arange(len(bags)), bags)
    ax.set(ylabel='tracking RMSE [N.m]', title='RMSE of torque error (cf. seed Figure 30)')
    ax.legend(fontsize=8)
    save_png(fig, buf)


def _by_assist(sigs: dict[float, dict], key: str, ylabel: str, title: str,
               buf: io.BytesIO) -> None:
    """Figures 31-32: one signal of one bag at every assist level."""
    fig, ax = pyplot().subplots(figsize=(9, 4), constrained_layout=True)
    for a, sig in sigs.items():
        y = sig['command_torque_nm'] - sig['joint_torque_nm'] if key == 'error' else sig[key]
        ax.plot(time_s(sig), y, lw=1, label=f'{a:.0f} %')
    ax.set(xlabel='time [s]', ylabel=ylabel, title=title)
    ax.legend(fontsize=8)
    save_png(fig, buf)


def draw_png(task: tuple) -> bytes:
    """One figure of :func:`_figures`, drawn wherever the runner sends it, as PNG bytes: the
    caller writes every file, so the output folder is written whole or not at all."""
    draw, args = task
    return png_bytes(draw, *args)


def _figures(runs: dict[str, dict], rows: list[Row], model: str) -> list[tuple[str, tuple]]:
    """(file name, :func:`draw_png` task) for every figure of one model."""
    bags = list(runs)
    first = runs[bags[0]]
    rmse_nm = {b: [next(r.tracking_rmse_nm for r in rows if r.bag == b and r.assist_percent == a)
                   for a in ASSISTS] for b in bags}
    figs = [(f'posture_{b}_{model}.png', (torque_figure, (runs[b][100.0],))) for b in bags]
    figs += [
        (f'required_torque_by_posture_{model}.png', (_by_posture, (runs, model))),
        (f'rmse_by_posture_{model}.png', (_rmse, (rmse_nm,))),
        (f'torque_by_assist_{model}.png',
         (_by_assist, (first, 'joint_torque_nm', 'motor torque delivered [N.m]',
                       f'Generated torque by % assist, {bags[0]} (cf. seed Figure 31)'))),
        (f'error_by_assist_{model}.png',
         (_by_assist, (first, 'error', 'torque error tau* - tau [N.m]',
                       f'Torque error by % assist, {bags[0]} (cf. seed Figure 32)')))]
    return figs


def _report(rows: list[Row], pngs: list[str]) -> str:
    lines = ['# The seed\'s experiments, rerun', '',
             'Every lift bag at 25-100 % assist through the graph of `ergoskel replay` '
             '(default parameters otherwise), under the seed\'s static tau_1 with its fixed '
             'load and under the dynamic one with the load from the insole. Torques per side '
             'of the device.', '',
             '| bag | model | assist % | required peak N.m | command peak N.m | delivered peak '
             'N.m | RMSE N.m | max error N.m | current peak A | BCF peak N unassisted -> with '
             'device | BCF reduction % | trips |',
             '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for r in rows:
        lines.append(
            f'| {r.bag} | {r.model} | {r.assist_percent:.0f} | {r.peak_required_torque_nm:.1f} | '
            f'{r.peak_command_torque_nm:.1f} | {r.peak_measured_torque_nm:.1f} | '
            f'{r.tracking_rmse_nm:.3f} | {r.tracking_max_abs_error_nm:.3f} | '
            f'{r.peak_current_a:.2f} | {r.peak_bcf_unassisted_n:.0f} -> '
            f'{r.peak_bcf_assisted_n:.0f} | {r.peak_bcf_reduction_percent:.1f} | {r.trips} |')
    lines += ['', 'The spring carries its share at every assist level, so BCF falls even at '
              '25 %; the motor adds the assist share of the rest.', '']
    lines += [f'![{p}]({p})' for p in pngs]
    return '\n'.join(lines) + '\n'


def experiments(bags: Sequence[str | Path], out_dir: str | Path,
                params: GraphParams | None = None, models=tuple(MODELS),
                jobs: int | None = None, scheduler: str | None = None) -> list[Row]:
    """Run every bag at every assist level under each model; write experiments.md, .json
    and figures.

    The runs, then the figures, go out as :class:`ergoskel_runtime.sweep.Runner` sends
    them (``jobs`` processes, or the Dask ``scheduler``); the table and the files are the same.
    """
    check_new(out_dir, 'report folder')  # before the runs, not after them
    params = params or GraphParams()
    bags = [Path(bag).absolute() for bag in bags]
    for bag in bags:
        trial_inputs(bag)   # read here once: a bad bag stops it now, and forked workers inherit
    tasks = [(bag, m, a, params) for m in models for bag in bags for a in ASSISTS]
    with Runner(jobs, scheduler, desc='experiments') as runner:
        done = runner.map(run_one, tasks)
        rows = [row for row, _, _ in done]
        runs: dict[str, dict] = {}
        for (bag, m, a, _), (_, _, sig) in zip(tasks, done):
            runs.setdefault(m, {}).setdefault(bag.name, {})[a] = sig
        figs = [f for m in models for f in _figures(runs[m], [r for r in rows if r.model == m],
                                                    m)]
        pngs = runner.map(draw_png, [task for _, task in figs])   # figures, like runs, in parallel
    with atomic_dir(Path(out_dir)) as tmp:
        for (name, _), png in zip(figs, pngs):
            (tmp / name).write_bytes(png)
        (tmp / 'experiments.md').write_text(_report(rows, [name for name, _ in figs]))
        table = [strict for _, strict, _ in done]
        (tmp / 'experiments.json').write_text(json.dumps(table, indent=2, allow_nan=False) + '\n')
    return rows
