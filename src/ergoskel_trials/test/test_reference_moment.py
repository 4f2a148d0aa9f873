"""The lab's L5/S1 moment as labs ship it: the CSV form, and any table with its columns named."""

import numpy as np
import pytest

from ergoskel_trials.reference_moment import ReferenceMomentError, parse_columns, read

T_S = np.array([0.0, 0.01, 0.25, 0.5, 0.9, 1.0])


def test_the_csv_form_reads_by_header_and_is_nan_outside_its_span(tmp_path):
    f = tmp_path / 'm.csv'
    f.write_text('time_s,l5s1_moment_nm,other\n0.0,10.0,1\n0.5,60.0,2\n0.9,20.0,3\n')
    got = read(f, T_S)
    np.testing.assert_allclose(got[:5], [10.0, 11.0, 35.0, 60.0, 20.0], rtol=0, atol=1e-12)
    assert np.isnan(got[5])


def test_a_headerless_lab_file_as_millard_et_al_ship_it(tmp_path):
    """stoopK_l5s1Bu.csv: no header, time on the lab's clock (12.40 s at the C3D's first
    frame, 50 Hz), then the moment about X, Y, Z; Y (column 2) is the sagittal one."""
    t = 12.40 + 0.02 * np.arange(51)
    moment_y = 5.0 + 200.0 * np.sin(np.pi * (t - t[0]))  # 5 N.m standing, 205 at the top
    table = np.column_stack([t, np.full_like(t, 3.0), moment_y, np.full_like(t, -7.0)])
    f = tmp_path / 'stoop1_l5s1Bu.csv'
    np.savetxt(f, table, delimiter=',', fmt='%.6f')
    got = read(f, T_S, parse_columns('time=0,moment=2'))
    want = np.interp(T_S, t - t[0], moment_y)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
    assert got[0] == pytest.approx(5.0, abs=1e-6)
    # The same file, its moment flexion positive and in N.mm: told so, the same numbers.
    np.savetxt(f, np.column_stack([t, -1000.0 * moment_y]), delimiter=' ', fmt='%.4f')
    np.testing.assert_allclose(read(f, T_S, parse_columns('time=0, moment=1, sign=-1, '
                                                          'unit=N.mm')), want, atol=1e-5)


def test_columns_by_header_name(tmp_path):
    f = tmp_path / 'm.tsv'
    f.write_text('Time\tMx\tMy\n100.0\t1\t-50\n100.5\t2\t-80\n101.0\t3\t-20\n')
    got = read(f, np.array([0.0, 0.25, 1.0]), parse_columns('time=Time,moment=My,sign=-1'))
    np.testing.assert_allclose(got, [50.0, 65.0, 20.0])


@pytest.mark.parametrize('spec, says', [
    ('moment=2', 'name the time column'),
    ('time=0,moment=2,sign=2', r'sign is \+1 or -1'),
    ('time=0,moment=2,unit=kg', 'give N.m or N.mm'),
    ('time=0,torque=2', 'roles time, moment, sign, unit'),
    ('time=0,moment=2,time=1', 'time is named twice'),
])
def test_a_bad_column_spec_says_what_is_wrong(spec, says):
    with pytest.raises(ReferenceMomentError, match=says):
        parse_columns(spec)


@pytest.mark.parametrize('text, spec, says', [
    ('0,1\n1,2\n', 'time=0,moment=5', 'moment=5 is past its 2 columns'),
    ('0,1\n1,2\n', 'time=Time,moment=1', 'no header row, so columns are numbers'),
    ('Time,My\n0,1\n1,2\n', 'time=Time,moment=Mz', "no column 'Mz'"),
    ('0,1\n1,2\n', 'time=1,moment=1', 'time and moment are both column 1'),
    ('0,1\n0,2\n', 'time=0,moment=1', 'its time rising'),
    ('0,1\n1,2\n', None, 'lacks the column.*no header row.*--reference-columns'),
    ('t,moment\n0,1\n1,2\n', None, 'lacks the column.*has: '),
])
def test_a_file_that_does_not_fit_is_refused_by_name(tmp_path, text, spec, says):
    f = tmp_path / 'ref.csv'
    f.write_text(text)
    with pytest.raises(ReferenceMomentError, match=says) as err:
        read(f, T_S, parse_columns(spec) if spec else None)
    assert str(err.value).startswith(str(f)) or 'ref.csv' in str(err.value)
