"""The export refuses a directory that is not an export with a type of its own (the editor answers 409)."""

from __future__ import annotations

import numpy as np
import pytest

from movement_common.trajectory import Sample
from movrec.tagging.export import ExportError, ExportRefused, write_export


def test_an_existing_directory_that_is_no_export_is_refused_not_failed(tmp_path):
    (tmp_path / 'mine').mkdir()
    sample = Sample('a', np.linspace(0.0, 1.0, 5), np.zeros((5, 2)))
    with pytest.raises(ExportRefused, match='not replacing'):
        write_export([sample], tmp_path / 'mine', 'test')
    with pytest.raises(ExportError) as nothing:
        write_export([], tmp_path / 'new', 'test')
    assert not isinstance(nothing.value, ExportRefused)
