"""Fuzzed bag ``metadata.yaml``: alias bombs, anchors, deep nesting, random YAML and mutations of a real one.

Property: ``bag_info`` and the frame reader give a :class:`BagError` naming the bag, or a summary and frames
of the recording that is really there; never another exception, never unbounded memory.
"""

import functools
import shutil
import tempfile
from pathlib import Path

import numpy as np
import yaml
from hypothesis import given
from hypothesis import strategies as st

from movement_common.bags import BagError, SkeletonBagReader, SkeletonBagWriter, bag_info
from movement_common.trajectory import Sample
from movement_synthesis.synth import synthesize

WORK = Path(tempfile.mkdtemp(prefix='movrec-fuzz-bag.'))


@functools.cache
def real_bag() -> tuple[Path, str]:
    """A 30-frame bag; returns its directory and its metadata text."""
    s = np.linspace(0, 1, 30)
    samples = [Sample('a', 2 * s, np.column_stack([s, s ** 2]), source='a')]
    rec = synthesize(samples, seed=0)
    path = WORK / 'bag'
    with SkeletonBagWriter(path) as w:
        for f in rec.frames[:30]:
            w.write(f)
    return path, (path / 'metadata.yaml').read_text()


def check(text: str) -> None:
    bag, _ = real_bag()
    (bag / 'metadata.yaml').write_text(text, encoding='utf-8', errors='surrogatepass')
    try:
        info = bag_info(bag)
        if text == real_bag()[1]:
            return
        with SkeletonBagReader(bag) as reader:
            frames = list(reader.frames())
    except BagError as exc:
        assert str(bag) in str(exc)
    else:
        assert info.message_count >= 0 and all(f.positions.shape[1] == 3 for f in frames)


SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-2 ** 70, 2 ** 70), st.floats(), st.text(max_size=8))
VALUES = st.recursive(SCALARS, lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
                      max_leaves=10)
KEYS = st.sampled_from(['version', 'storage_identifier', 'relative_file_paths', 'duration', 'starting_time',
                        'message_count', 'topics_with_message_count', 'compression_format', 'compression_mode',
                        'files', 'custom_data', 'ros_distro'])


@given(st.dictionaries(KEYS, VALUES, max_size=4), st.booleans())
def test_fields_replaced_by_random_yaml(changes, drop):
    _, text = real_bag()
    doc = yaml.safe_load(text)
    info = doc['rosbag2_bagfile_information']
    for key, value in changes.items():
        if drop:
            info.pop(key, None)
        else:
            info[key] = value
    check(yaml.safe_dump(doc, allow_unicode=True))


@given(st.integers(2, 12), st.integers(2, 12), st.sampled_from(['custom_data', 'bomb', 'topics_with_message_count']))
def test_alias_bombs(width, depth, where):
    _, text = real_bag()
    lines = ['a0: &a0 [' + ', '.join(['lol'] * width) + ']']
    lines += [f'a{k}: &a{k} [' + ', '.join([f'*a{k - 1}'] * width) + ']' for k in range(1, depth)]
    block = ''.join(f'    {ln}\n' for ln in lines)
    check(text.replace('rosbag2_bagfile_information:\n', f'rosbag2_bagfile_information:\n  {where}:\n{block}', 1))


@given(st.integers(1, 5_000), st.sampled_from(['[', '{a: ', '- ']))
def test_deep_nesting(depth, opener):
    _, text = real_bag()
    closer = {'[': ']', '{a: ': '}', '- ': ''}[opener]
    nested = opener * depth + '1' + closer * depth if closer else ''.join(
        '  ' * k + '- \n' for k in range(min(depth, 2000))) + '  ' * min(depth, 2000) + '1\n'
    check(text + f'  custom_data: {nested}\n' if closer else text + '  custom_data:\n' + nested)


@given(st.lists(st.tuples(st.integers(0, 10 ** 6), st.sampled_from(['delete', 'duplicate', 'insert', 'swap'])),
                max_size=4), st.text(max_size=30))
def test_mutated_lines(edits, insert):
    _, text = real_bag()
    lines = text.splitlines()
    for where, op in edits:
        k = where % max(1, len(lines))
        if op == 'delete' and lines:
            del lines[k]
        elif op == 'duplicate' and lines:
            lines.insert(k, lines[k])
        elif op == 'insert':
            lines.insert(k, insert)
        elif op == 'swap' and len(lines) > 1:
            lines[k], lines[k - 1] = lines[k - 1], lines[k]
    check('\n'.join(lines) + '\n')


@given(st.text(max_size=300))
def test_random_text(text):
    check(text)


def teardown_module() -> None:
    shutil.rmtree(WORK, ignore_errors=True)
