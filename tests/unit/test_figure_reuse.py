"""A figure is drawn again exactly when what it is drawn from changed
(:mod:`iadsim.reproduce.figures`): its PNG carries the digest of its inputs."""

import numpy as np

from iadsim.reproduce import figures

KAPPA_HAT, ETA_HAT = np.logspace(-3, 3, 6), np.logspace(-1.3, 0.7, 5)


def draw(path, regimes, title="Fig 7a"):
    return figures.regime_maps(KAPPA_HAT, ETA_HAT, {title: regimes}, path)


def test_unchanged_inputs_are_not_drawn_again_and_any_change_is(tmp_path):
    path = tmp_path / "map.png"
    regimes = np.full((5, 6), "stable")
    assert draw(path, regimes) == path
    first, key = path.read_bytes(), figures.drawn_from(path)
    assert key == figures.inputs_digest("regime_maps", [KAPPA_HAT, ETA_HAT,
                                                        {"Fig 7a": regimes}])
    mtime = path.stat().st_mtime_ns
    assert draw(path, regimes.copy()) == path  # equal data, another array: not drawn
    assert path.stat().st_mtime_ns == mtime and path.read_bytes() == first

    changed = regimes.copy()
    changed[2, 3] = "divergent"  # one cell
    draw(path, changed)
    assert figures.drawn_from(path) not in (None, key) and path.read_bytes() != first
    key = figures.drawn_from(path)
    draw(path, changed, title="Fig 7b")  # the title is an input too
    assert figures.drawn_from(path) != key


def test_a_damaged_or_foreign_png_is_drawn_again(tmp_path):
    path = tmp_path / "map.png"
    regimes = np.full((5, 6), "stable")
    path.write_bytes(b"not a png")
    draw(path, regimes)
    key = figures.drawn_from(path)
    assert key is not None and path.read_bytes().startswith(b"\x89PNG")
    figures.plt.imsave(path, np.zeros((4, 4)))  # a PNG without the digest
    assert figures.drawn_from(path) is None
    draw(path, regimes)
    assert figures.drawn_from(path) == key


def test_inputs_without_a_stable_digest_are_always_drawn(tmp_path):
    assert figures.inputs_digest("x", [np.array([object()])]) is None
    names = np.array(["stable", "divergent"], dtype=object)  # regimes as xarray gives them
    assert figures.inputs_digest("x", [names]) == figures.inputs_digest("x", [names.copy()])
    assert figures.inputs_digest("x", [names]) != figures.inputs_digest("x", [names[::-1]])
    assert figures.inputs_digest("x", [object()]) is None
    assert figures.inputs_digest("x", [1.0]) != figures.inputs_digest("x", [1])
    assert figures.inputs_digest("x", [np.zeros(2)]) != figures.inputs_digest("x", [np.zeros(3)])
