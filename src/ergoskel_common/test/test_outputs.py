"""The output rule and the refusal style, on their own."""

import os

import pytest

from ergoskel_common.outputs import OutputError, atomic_dir, atomic_file, check_into, check_new
from ergoskel_common.refusal import MAX_CHARS, listing, one_line, quote


def test_quote_keeps_a_short_value_and_cuts_a_long_one_to_60_characters():
    assert quote('kp') == "'kp'"
    assert quote(0.5) == '0.5' and quote([1, 2]) == '[1, 2]'
    long = quote('x' * 1000)
    assert long == repr('x' * 57) + '...'
    assert len(long) == 57 + 2 + 3


def test_listing_shows_five_and_counts_the_rest():
    assert listing('abc') == 'a, b, c'
    assert listing([]) == 'none'
    assert listing(range(12)) == '0, 1, 2, 3, 4 and 7 more'
    assert listing(['y' * 100]) == 'y' * 57 + '...'


def test_one_line_folds_whitespace_and_cuts_at_300():
    assert one_line('a\n  b\tc') == 'a b c'
    cut = one_line('w ' * 400)
    assert len(cut) <= MAX_CHARS and cut.endswith(' [...]')


def test_a_new_path_in_a_writable_folder_passes(tmp_path):
    assert check_new(tmp_path / 'new') == tmp_path / 'new'
    assert sorted(os.listdir(tmp_path)) == []  # the write probe leaves nothing


@pytest.mark.parametrize('kind, why', [
    ('folder', 'exists'), ('empty folder', 'exists'), ('file', 'exists'),
    ('dangling link', 'is a dangling symlink'), ('link', 'is a symlink'),
    ('under a file', 'is a file, not a folder'), ('missing parent', 'does not exist'),
])
def test_every_kind_of_unusable_output_is_refused_naming_it(tmp_path, kind, why):
    out = tmp_path / 'out'
    if kind == 'folder':
        out.mkdir()
        (out / 'x').write_text('keep')
    elif kind == 'empty folder':
        out.mkdir()
    elif kind == 'file':
        out.write_text('keep')
    elif kind == 'dangling link':
        out.symlink_to(tmp_path / 'nowhere')
    elif kind == 'link':
        (tmp_path / 'real').mkdir()
        out.symlink_to(tmp_path / 'real')
    elif kind == 'under a file':
        (tmp_path / 'f').write_text('keep')
        out = tmp_path / 'f' / 'out'
    else:
        out = tmp_path / 'no' / 'out'
    with pytest.raises(OutputError) as err:
        check_new(out)
    assert str(err.value).startswith(f'{out}: ') and why in str(err.value)


def test_a_folder_nothing_can_be_made_in_is_refused():
    with pytest.raises(OutputError, match=r'^/sys/x: cannot write in /sys \('):
        check_new('/sys/x')


def test_an_output_inside_an_input_is_refused(tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(OutputError, match='inside the input'):
        check_new(tmp_path / 'bag' / 'out', inputs=[tmp_path / 'bag'])
    assert check_new(tmp_path / 'out', inputs=[tmp_path / 'bag']) == tmp_path / 'out'


def test_atomic_dir_lands_whole_or_leaves_nothing(tmp_path):
    with atomic_dir(tmp_path / 'ok') as tmp:
        (tmp / 'a.txt').write_text('1')
    assert os.listdir(tmp_path / 'ok') == ['a.txt']
    with pytest.raises(RuntimeError):
        with atomic_dir(tmp_path / 'bad') as tmp:
            (tmp / 'a.txt').write_text('1')
            raise RuntimeError('half way')
    assert sorted(os.listdir(tmp_path)) == ['ok']


def test_atomic_file_refuses_what_appeared_meanwhile_and_keeps_it(tmp_path):
    assert atomic_file(tmp_path / 'p.yaml', 'a: 1\n').read_text() == 'a: 1\n'
    with pytest.raises(OutputError, match='exists'):
        atomic_file(tmp_path / 'p.yaml', 'b: 2\n')
    assert (tmp_path / 'p.yaml').read_text() == 'a: 1\n'
    assert sorted(os.listdir(tmp_path)) == ['p.yaml']


def test_check_into_takes_an_existing_folder_but_not_a_file_or_link(tmp_path):
    assert check_into(tmp_path) == tmp_path
    (tmp_path / 'f').write_text('x')
    with pytest.raises(OutputError, match='is a file'):
        check_into(tmp_path / 'f')
    (tmp_path / 'l').symlink_to(tmp_path)
    with pytest.raises(OutputError, match='is a symlink'):
        check_into(tmp_path / 'l')
