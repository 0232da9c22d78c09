"""The per-subject spring-curve figure (toe_opt.subject_plots): which points it draws, relative
to each body's locked toe, and a PNG of the expected size."""
import pytest

from toe_opt.subject_plots import _relative, plot_subject_curves


def _row(subject, height, costs, verified, star=None):
    ks = [0.0, 0.56, 0.98, 1.4, 'inf']
    return {'subject': subject, 'height_m': height, 'mass_kg': 60.0,
            'points': [{'k_nm_per_deg': k, 'cost': c, 'verified': v}
                       for k, c, v in zip(ks, costs, verified)],
            'optimum': star or {'verified': False, 'cost': None, 'k_nm_per_deg': None}}


def test_each_body_is_drawn_relative_to_its_own_locked_toe_verified_points_only(tmp_path):
    a = _row(1, 1.60, [3.0, 1.1, 1.2, 1.3, 1.0], [False, True, True, True, True],
             {'verified': True, 'cost': 0.95, 'k_nm_per_deg': 0.03})
    b = _row(2, 1.80, [2.0, 2.4, 2.6, 2.8, 2.0], [False, True, False, True, False])
    ks, rel, star = _relative(a)
    assert ks == [0.56, 0.98, 1.4] and rel == pytest.approx([1.1, 1.2, 1.3])
    assert star == {'k': 0.03, 'rel': pytest.approx(0.95)}
    assert _relative(b) == ([], [], None)          # no verified locked toe: nothing to divide by
    path = plot_subject_curves({'subjects': [a, b]}, str(tmp_path / 'figs'))
    assert path.endswith('spring_curve_subjects.png')
    import numpy as np
    from PIL import Image
    with Image.open(path) as im:
        assert im.size == (1320, 484)
        assert len(np.unique(np.asarray(im.convert('L')))) > 20      # drawn, not blank
