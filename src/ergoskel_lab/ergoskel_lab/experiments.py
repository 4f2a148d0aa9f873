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
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ergoskel_estimation.required_torque import SEED_MODEL
from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import atomic_dir, read_topics
from ergoskel_runtime.graph import GraphParams, run
from ergoskel_runtime.replay import at_bag_rate, check_inputs
from ergoskel_runtime.report import pyplot, strict_numbers, summarize, torque_figure

ASSISTS = (25.0, 50.0, 75.0, 100.0)
MODELS = {'static': SEED_MODEL, 'dynamic': {'model': 'dynamic', 'load_mode': 'estimated'}}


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


def run_bag(bag: Path, params: GraphParams, assists=ASSISTS, model: str = ''
            ) -> tuple[list[Row], dict]:
    """One bag at each assist level: the rows, and the signals of each run by assist."""
    inputs = read_topics(bag, T.REQUIRED_INPUTS)
    p0 = at_bag_rate(params, bag, check_inputs(bag, inputs))
    rows, sigs = [], {}
    for a in assists:
        p = p0.updated('required_torque', {'assist_percent': a})
        sig = run(inputs, p)
        s = summarize(sig, p)
        rows.append(Row(bag.name, model, a, *(s[f.name] for f in dataclasses.fields(Row)[3:-1]),
                        s['safety']['trips']))
        sigs[a] = sig
    return rows, sigs


def _plots(out: Path, runs: dict[str, dict], rows: list[Row], model: str) -> list[str]:
    plt = pyplot()
    names = []

    def save(fig, name):
        name = name.replace('.png', f'_{model}.png')
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        names.append(name)

    def t_s(sig):
        return (sig['stamp_ns'] - sig['stamp_ns'][0]) * 1e-9

    for bag, sigs in runs.items():
        names.append(torque_figure(sigs[100.0], out / f'posture_{bag}_{model}.png').name)
    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    for bag, sigs in runs.items():
        ax.plot(t_s(sigs[100.0]), sigs[100.0]['body_torque_nm'], lw=1, label=bag)
    ax.set(xlabel='time [s]', ylabel='required torque tau_1 [N.m]',
           title=f'Torque requirement by posture, {model} model (cf. seed Figure 29)')
    ax.legend(fontsize=8)
    save(fig, 'required_torque_by_posture.png')

    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    bags = list(runs)
    width = 0.8 / len(ASSISTS)
    for j, a in enumerate(ASSISTS):
        vals = [next(r.tracking_rmse_nm for r in rows if r.bag == b and r.assist_percent == a)
                for b in bags]
        ax.bar(np.arange(len(bags)) + (j - 1.5) * width, vals, width, label=f'{a:.0f} %')
    ax.set_xticks(np.arange(len(bags)), bags)
    ax.set(ylabel='tracking RMSE [N.m]', title='RMSE of torque error (cf. seed Figure 30)')
    ax.legend(fontsize=8)
    save(fig, 'rmse_by_posture.png')

    first = runs[bags[0]]
    for key, ylabel, name, title in (
            ('joint_torque_nm', 'motor torque delivered [N.m]', 'torque_by_assist.png',
             f'Generated torque by % assist, {bags[0]} (cf. seed Figure 31)'),
            ('error', 'torque error tau* - tau [N.m]', 'error_by_assist.png',
             f'Torque error by % assist, {bags[0]} (cf. seed Figure 32)')):
        fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
        for a, sig in first.items():
            y = (sig['command_torque_nm'] - sig['joint_torque_nm'] if key == 'error'
                 else sig[key])
            ax.plot(t_s(sig), y, lw=1, label=f'{a:.0f} %')
        ax.set(xlabel='time [s]', ylabel=ylabel, title=title)
        ax.legend(fontsize=8)
        save(fig, name)
    return names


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
                params: GraphParams | None = None, models=tuple(MODELS)) -> list[Row]:
    """Run every bag at every assist level under each model; write experiments.md, .json
    and figures."""
    params = params or GraphParams()
    rows, runs = [], {}
    for model in models:
        p = params.updated('required_torque', MODELS[model])
        for bag in bags:
            r, sigs = run_bag(Path(bag), p, model=model)
            rows += r
            runs.setdefault(model, {})[Path(bag).name] = sigs
    with atomic_dir(Path(out_dir)) as tmp:
        pngs = [n for m in models for n in _plots(tmp, runs[m], [r for r in rows if r.model == m],
                                                  m)]
        (tmp / 'experiments.md').write_text(_report(rows, pngs))
        # Strict JSON: a NaN number becomes null with the reason beside it.
        table = [strict_numbers(dataclasses.asdict(r), runs[r.model][r.bag][r.assist_percent])
                 for r in rows]
        (tmp / 'experiments.json').write_text(json.dumps(table, indent=2, allow_nan=False) + '\n')
    return rows
