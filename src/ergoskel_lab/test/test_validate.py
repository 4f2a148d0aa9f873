"""``ergoskel validate``: insole against force plate and markers, in numbers and in a report."""

import math
import re

import numpy as np
import pytest

from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import BagError, read_topics, write_bag
from ergoskel_runtime.graph import GraphParams
from ergoskel_trials.synth import LiftSpec, simulate, write_trial
from ergoskel_lab.validate import (TRUTH_TOPICS, VALIDATE_TOPICS, agreement, cells,
                                      compare_trial, validate)

WOBBLE = np.array([0.1, -0.1, 0.1, -0.1, 0.0])  # sums to 0, sum of squares 0.04
TRUTH = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
# A heavy lifter stooping: the heel sensor goes past its 667 N rating for ~4 % of the trial.
# (A squat with the same masses keeps the heel under it: the load moves to the forefoot.)
# 250 Hz keeps writing and reading the bag fast; nothing here depends on the rate.
HEAVY = LiftSpec(posture='stoop', body_mass_kg=150.0, load_kg=40.0, rate_hz=250.0)


# --- agreement() on numbers worked out by hand -------------------------------------------------

def test_agreement_by_hand():
    a = agreement(TRUTH + WOBBLE, TRUTH, 'x', 'N')
    assert a.n == 5 and a.name == 'x' and a.unit == 'N'
    assert a.mean_diff == pytest.approx(0.0, abs=1e-15)
    assert a.sd_diff == pytest.approx(0.1)                  # sqrt(0.04 / (5 - 1))
    assert (a.loa_low, a.loa_high) == pytest.approx((-0.196, 0.196))
    assert a.rmse == pytest.approx(math.sqrt(0.04 / 5))     # 0.08944
    assert a.percent_error == pytest.approx(100 * math.sqrt(0.008) / 4.0)  # range 5 - 1
    assert a.p_value == pytest.approx(1.0, abs=1e-9)        # t = 0
    assert a.spearman_rho == pytest.approx(1.0)             # 1.1 < 1.9 < 3.1 < 3.9 < 5: same order
    assert a.saturated_share == 0.0


def test_constant_bias_is_significant():
    a = agreement(TRUTH + 2.0 + WOBBLE, TRUTH, 'x', 'N')
    assert a.mean_diff == pytest.approx(2.0)
    assert a.sd_diff == pytest.approx(0.1)
    assert (a.loa_low, a.loa_high) == pytest.approx((1.804, 2.196))
    assert a.rmse == pytest.approx(math.sqrt(4.008))        # mean of (2 + w)^2 = 4 + 0.008
    # t = 2 / (0.1 / sqrt 5) = 44.7 on 4 degrees of freedom
    assert a.p_value < 1e-5
    assert a.spearman_rho == pytest.approx(1.0)             # a bias does not change the ranks


def test_nans_dropped_pairwise_and_saturation_counted():
    est = np.concatenate([TRUTH + WOBBLE, [np.nan, 7.0]])
    truth = np.concatenate([TRUTH, [6.0, np.nan]])
    sat = np.zeros((7, 4), dtype=bool)
    sat[0, 3] = True     # one sensor of one kept sample
    sat[5, :] = True     # a dropped sample does not count
    a = agreement(est, truth, 'x', 'N', sat)
    assert a.n == 5
    assert a.sd_diff == pytest.approx(0.1)
    assert a.saturated_share == pytest.approx(1 / 5)


def test_agreement_refuses_too_few_samples():
    with pytest.raises(ValueError, match='force: only 2 samples'):
        agreement([1.0, 2.0, np.nan], [1.0, 2.0, 3.0], 'force', 'N')


# --- the bundled bag ----------------------------------------------------------------------------

@pytest.fixture(scope='module')
def stoop_pairs(stoop_bag):
    return compare_trial(stoop_bag, GraphParams())


@pytest.fixture(scope='module')
def heavy_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('heavy') / 'heavy_stoop'
    write_trial(path, HEAVY)
    return path


@pytest.fixture(scope='module')
def heavy_pairs(heavy_bag):
    return compare_trial(heavy_bag, GraphParams())


def _agree(pairs, name, scale=1.0):
    e, t, s = pairs[name]
    return agreement(scale * e, scale * t, name, 'N' if name == 'force' else 'mm', s)


def test_truth_is_the_generators_truth(stoop_pairs):
    """The truth side is what synth made: plate fz exactly; COP and HD to marker noise."""
    trial = simulate(LiftSpec())  # the bundled bag is the default spec (bags/README.md)
    assert np.allclose(stoop_pairs['force'][1], trial['grf_n'][:, 2], atol=1e-9)
    # COP = plate y - RHEE y: the RHEE marker carries 0.3 mm noise, so 2 mm is > 6 sigma.
    assert np.nanmax(np.abs(stoop_pairs['cop'][1] - trial['true']['cop_insole_m'])) < 2e-3
    # HD from RFIN and two pelvis markers: noise sqrt(0.3^2 + 0.3^2 / 2) = 0.37 mm per sample.
    e, t, _ = stoop_pairs['hd']
    assert np.nanmax(np.abs(t - trial['true']['hd_m'])) < 3e-3
    # HD only where the torso is flexed beyond 5°: the IMU's 0.1° noise moves a few samples.
    flexed = np.count_nonzero(trial['true']['torso_flexion_rad'] > math.radians(5))
    assert abs(np.count_nonzero(np.isfinite(t)) - flexed) <= 10
    assert np.all(np.isnan(e) == np.isnan(t))


def test_force_agrees_on_bundled_bag(stoop_pairs):
    """Measured: bias +0.56 N, SD 0.96 N, RMSE 1.11 N, rho 0.994, no saturation.

    What is left after calibration: the polynomial's fit to each sensor's
    gain-scaled curve (~1 N), 2 mV noise x ~70-100 N/V (~0.2 N a sensor) and
    the 1.2 mV 12-bit step (~0.1 N). 3 N leaves ~3x margin and still fails
    if one sensor's 3-5 % gain were missed (~8-14 N on the 275 N heel load).
    """
    a = _agree(stoop_pairs, 'force')
    assert a.n == 7800 and a.saturated_share == 0.0
    assert abs(a.mean_diff) < 3.0 and a.rmse < 3.0 and a.loa_high - a.loa_low < 6.0
    assert a.percent_error < 1.0                 # of a 327-499 N range
    assert a.spearman_rho > 0.98                 # the brief asks > 0.9; measured 0.995


def test_cop_agrees_on_bundled_bag(stoop_pairs):
    """Measured: bias +0.49 mm, SD 0.63 mm, RMSE 0.80 mm, rho 0.975.

    The generator's insole model reproduces the plate COP through the Table 4
    weights, so only voltage noise and the RHEE marker's 0.3 mm noise remain;
    4 mm (1.5 % of the 266 mm sole) leaves ~5x margin, and a frame mistake
    (forgetting RHEE's -53 mm) fails it by far.
    """
    a = _agree(stoop_pairs, 'cop', 1e3)
    assert abs(a.mean_diff) < 2.0 and a.rmse < 4.0 and a.spearman_rho > 0.95


def test_hd_agrees_on_bundled_bag(stoop_pairs):
    """Measured over the lift (torso > 5°): bias +17 mm, SD 39 mm, RMSE 42 mm, rho 0.975.

    HD is a regression (Eq. 9), not a measurement: its defaults fit nine
    trials with RMSE 26 mm over all samples, and it overshoots on the flexed
    part (~11 % of the range; the seed saw ±20 %). Bounds keep ~1.5x margin.
    """
    a = _agree(stoop_pairs, 'hd', 1e3)
    assert abs(a.mean_diff) < 30.0 and a.rmse < 60.0 and a.percent_error < 20.0
    assert a.spearman_rho > 0.95


# --- honest disagreement: saturated sensors -------------------------------------------------------

def test_saturation_degrades_force(stoop_pairs, heavy_pairs):
    """Measured: 4.3 % saturated, bias -3.2 N, RMSE 22 N; -98 N on the saturated samples."""
    _, _, sat = heavy_pairs['force']
    assert 0.02 < np.mean(sat) < 0.2
    heavy, base = _agree(heavy_pairs, 'force'), _agree(stoop_pairs, 'force')
    assert heavy.saturated_share == pytest.approx(np.mean(sat))
    assert heavy.rmse > 10.0 and heavy.rmse > 10 * base.rmse  # 22 N against 1.1 N
    assert heavy.loa_high - heavy.loa_low > 10 * (base.loa_high - base.loa_low)
    # A saturated sensor reads its 667 N rating, so the insole can only under-read there.
    e, t, _ = heavy_pairs['force']
    on_sat = agreement(e[sat], t[sat], 'force', 'N')
    off_sat = agreement(e[~sat], t[~sat], 'force', 'N')
    assert on_sat.mean_diff < -20.0 and on_sat.loa_high < 0.0   # measured -98 N, -15 N
    # Unsaturated, it is as good as on the light lift (measured RMSE 2.0 N; the curve is
    # flatter at these loads, so the same 2 mV of noise is more newtons: 5 N, not 3 N).
    assert abs(off_sat.mean_diff) < 5.0 and off_sat.rmse < 5.0


def test_markers_at_a_lower_rate_are_held(heavy_bag, heavy_pairs, tmp_path):
    """Markers on every 4th insole stamp: each insole sample takes the latest marker."""
    every4 = np.arange(heavy_pairs['force'][0].size) % 4 == 0
    bag = _rewrite(heavy_bag, tmp_path / 'slow_markers',
                   mask={t.name: every4 for t in T.MARKER_TOPICS.values()})
    slow = compare_trial(bag, GraphParams())
    held = np.maximum.accumulate(np.where(every4, np.arange(every4.size), 0))
    _, cop_full, _ = heavy_pairs['cop']
    fz = heavy_pairs['force'][1]
    # plate COP is at every stamp; only RHEE is held: rebuild plate y - held RHEE y by hand
    cols = read_topics(heavy_bag, (T.MARKER_TOPICS['RHEE'], T.FORCEPLATE_COP))
    rhee, plate = cols[T.MARKER_TOPICS['RHEE'].name]['y'], cols[T.FORCEPLATE_COP.name]['y']
    assert np.allclose(slow['cop'][1], plate - rhee[held], atol=1e-12)
    assert np.allclose(slow['cop'][1][every4], cop_full[every4], atol=1e-12)
    assert np.array_equal(slow['force'][1], fz)


# --- validate(): the report, whole or not at all --------------------------------------------------

def _rewrite(src, dst, drop=(), mask=None, edit=None):
    """``src`` rewritten with topics dropped, published on a subset of stamps, or edited."""
    cols = read_topics(src, (*VALIDATE_TOPICS, *TRUTH_TOPICS))
    stamps = cols[T.INSOLE_VOLTAGE.name]['stamp_ns']
    streams = []
    for topic in (*VALIDATE_TOPICS, *TRUTH_TOPICS):
        if topic.name in drop:
            continue
        sig = {k: v.copy() for k, v in cols[topic.name].items() if k != 'stamp_ns'}
        if edit:
            edit(topic, sig)
        streams.append((topic, sig, (mask or {}).get(topic.name)))
    write_bag(dst, stamps, streams)
    return dst


@pytest.fixture(scope='module')
def validated(stoop_bag, heavy_bag, tmp_path_factory):
    out = tmp_path_factory.mktemp('validate') / 'report'
    return out, validate([stoop_bag, heavy_bag], out)


def test_report_carries_the_numbers(validated, stoop_pairs, heavy_pairs):
    out, pooled = validated
    text = (out / 'report.md').read_text(encoding='utf-8')
    assert [a.name for a in pooled] == ['force', 'cop', 'hd']
    assert [a.unit for a in pooled] == ['N', 'mm', 'mm']
    for a in pooled:
        row = '| all bags | ' + ' | '.join(cells(a)) + ' |'
        assert row in text
        # the documented formats, spelled out independently of cells()
        assert f'| {a.n} | {a.mean_diff:.4g} | {a.sd_diff:.4g} |' in text
        assert f'{a.loa_low:.4g} to {a.loa_high:.4g}' in text
        assert f'{a.spearman_rho:.4f}' in text and f'{a.rmse:.4g}' in text
    force = pooled[0]
    assert force.n == 7800 + 1950
    assert force.saturated_share == pytest.approx(np.mean(heavy_pairs['force'][2]) * 1950 / 9750)
    # per-bag rows are the per-bag agreements
    for name, pairs in (('stoop_10kg', stoop_pairs), ('heavy_stoop', heavy_pairs)):
        a = _agree(pairs, 'force')
        assert '| ' + ' | '.join([name, *cells(a)]) + ' |' in text
    heavy_row = next(r for r in text.splitlines() if r.startswith('| heavy_stoop |'))
    assert not heavy_row.endswith('| 0.00 % |')  # the saturated share shows
    assert 'limits of agreement' in text and 'Spearman' in text and '5°' in text


def test_every_linked_figure_exists(validated):
    out, _ = validated
    text = (out / 'report.md').read_text(encoding='utf-8')
    links = re.findall(r'!\[[^\]]*\]\(([^)]+)\)', text)
    assert len(links) == 10  # force, cop, hd: 3 each; the L5/S1 moment: 1 (generated bags)
    for kind in ('time_series', 'bland_altman', 'scatter'):
        for q in ('force', 'cop', 'hd'):
            assert f'{q}_{kind}.png' in links
    assert 'moment_time_series.png' in links
    for name in links:
        assert (out / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert sorted(p.name for p in out.iterdir()) == sorted([*links, 'report.md'])


@pytest.mark.parametrize('drop, lost', [
    ((T.MARKER_TOPICS['RFIN'].name,), ('hd',)),  # a lab trial without a hand marker
    ((T.MARKER_TOPICS['RHEE'].name,), ('cop',)),
    ((T.FORCEPLATE_COP.name,), ('cop',)),
    ((T.FORCEPLATE_WRENCH.name,), ('force', 'cop')),
])
def test_a_bag_without_a_quantitys_truth_is_compared_on_the_rest(stoop_bag, heavy_bag,
                                                                 tmp_path, drop, lost):
    bag = _rewrite(heavy_bag, tmp_path / 'no_truth', drop=drop)
    out = tmp_path / 'out'
    alone = validate([bag], tmp_path / 'alone')
    assert [a.name for a in alone] == [q for q in ('force', 'cop', 'hd') if q not in lost]
    both = validate([stoop_bag, bag], out)
    assert [a.name for a in both] == ['force', 'cop', 'hd']  # the stoop has them all
    text = (out / 'report.md').read_text(encoding='utf-8')
    for q in lost:
        assert f'* `no_truth`: {q} (no `{drop[0]}`' in text
        section = text.split(f'## {q}:')[1].split('\n## ')[0]
        assert '| no_truth |' not in section and f'| {stoop_bag.name} |' in section
    kept = [q for q in ('force', 'cop', 'hd') if q not in lost]
    for q in kept:
        assert '| no_truth |' in text.split(f'## {q}:')[1].split('\n## ')[0]
    assert '## moment' in text  # the L5/S1 moment needs none of the markers


def test_a_bag_with_no_truth_at_all_writes_nothing(stoop_bag, heavy_bag, tmp_path):
    bag = _rewrite(heavy_bag, tmp_path / 'no_truth', drop=[t.name for t in TRUTH_TOPICS])
    out = tmp_path / 'out'
    with pytest.raises(BagError, match='nothing to compare') as err:
        validate([stoop_bag, bag], out)
    assert str(bag) in str(err.value)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ['no_truth']  # no partial folder


def test_no_samples_to_compare_is_a_clear_error(heavy_bag, tmp_path):
    def upright(topic, sig):
        if topic is T.JOINT_STATES:
            sig['torso_flexion_rad'][:] = 0.0
    bag = _rewrite(heavy_bag, tmp_path / 'upright', edit=upright)
    with pytest.raises(BagError, match='no hd samples with the torso flexed beyond 5°') as err:
        validate([bag], tmp_path / 'out')
    assert str(bag) in str(err.value)
    assert not (tmp_path / 'out').exists()
