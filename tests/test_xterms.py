"""The simulator's option for the paper's X terms (``[line] x_terms``, sim/xterms.py).

With the option the linearised simulator has exactly the paper's X coefficients of eqs. (2)
and (4) and nothing else changes; its U → T2 zero is in the right half-plane exactly when
the paper's constraint says (L2 > 2 L1, the constant term of D_ad); a held dancer does not
see the terms; the line file's key is parsed and a wrong value refused in one line.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from webtension.errors import ParameterError
from webtension.model.paper_active import active_matrices
from webtension.sim import dancer_subsystem, load_line
from webtension.sim.line import builtin_line_path
from webtension.sim.physics import PS_X_DN, PS_X_UP


def _with(line, *, x_terms: bool, l1: float | None = None, l2: float | None = None):
    spans = list(line.spans)
    if l1 is not None:
        spans[4] = dataclasses.replace(spans[4], length=l1)  # span5: L1 of the active dancer
        spans[5] = dataclasses.replace(spans[5], length=l2)  # span6: L2
    return dataclasses.replace(line, spans=tuple(spans),
                               settings=dataclasses.replace(line.settings, x_terms=x_terms))


@pytest.fixture(scope="module")
def osu():
    return load_line("osu")


def test_linearisation_has_the_papers_x_coefficients_and_nothing_else(osu) -> None:
    off = dancer_subsystem(_with(osu, x_terms=False), "active")
    on = dancer_subsystem(_with(osu, x_terms=True), "active")
    paper, _, _, _ = active_matrices(on.section, x_terms=True)
    s = on.section
    assert on.A[1, 5] == pytest.approx(s.a / s.tau1**2, rel=1e-9)
    assert on.A[3, 5] == pytest.approx(s.a * (1.0 / s.tau2 - 1.0 / s.tau1) / s.tau2, rel=1e-9)
    assert on.A[1, 5] == pytest.approx(paper[1, 5], rel=1e-9)
    assert on.A[3, 5] == pytest.approx(paper[3, 5], rel=1e-9)
    assert off.A[1, 5] == 0.0 and off.A[3, 5] == 0.0
    changed = np.abs(on.A - off.A) > 1e-9 * (1.0 + np.abs(off.A))
    assert {tuple(ij) for ij in np.argwhere(changed)} == {(1, 5), (3, 5)}
    np.testing.assert_array_equal(on.B, off.B)


def _rhp_zeros(sub) -> np.ndarray:
    """Zeros of U → T2 of the simulator's 6-state subsystem (T2 is state 3, U input 2)."""
    a, b = sub.A, sub.B[:, [2]]
    c = np.zeros((1, a.shape[0]))
    c[0, 3] = 1.0
    # Invariant zeros: the finite generalised eigenvalues of [[A, B], [C, 0]] vs diag(I, 0).
    n = a.shape[0]
    big = np.block([[a, b], [c, np.zeros((1, 1))]])
    e = np.zeros_like(big)
    e[:n, :n] = np.eye(n)
    import scipy.linalg

    z = scipy.linalg.eigvals(big, e)
    z = z[np.isfinite(z)]
    return z[z.real > 1e-9 * max(1.0, float(np.max(np.abs(z))))]


@pytest.mark.parametrize(("ratio", "expect_rhp"), [(1.0, False), (1.8, False), (2.3, True),
                                                   (3.0, True)])
def test_the_rhp_zero_appears_where_the_paper_says(osu, ratio: float, expect_rhp: bool) -> None:
    total = 2.2
    l1 = total / (1.0 + ratio)
    on = dancer_subsystem(_with(osu, x_terms=True, l1=l1, l2=total - l1), "active")
    off = dancer_subsystem(_with(osu, x_terms=False, l1=l1, l2=total - l1), "active")
    assert (_rhp_zeros(on).size > 0) is expect_rhp
    assert _rhp_zeros(off).size == 0  # mass balance alone: no RHP zero at any ratio
    if expect_rhp:
        # The paper's D_ad (13) with γ = 0 has its positive root near β(2/τ2 − 1/τ1)'s sign
        # change; the simulator's (γ ≠ 0, the (1 + e) factors) lies within 5 % of the paper's.
        paper, pb, _, _ = active_matrices(on.section, x_terms=True)
        ref = _rhp_zeros(dataclasses.replace(on, A=paper, B=pb))
        assert ref.size == 1
        assert float(np.max(_rhp_zeros(on).real)) == pytest.approx(float(ref[0].real),
                                                                   rel=0.05)


def test_a_held_dancer_does_not_see_the_terms(osu) -> None:
    from webtension.sim.engine import simulate

    locked = osu.with_locked()
    runs = [simulate(_with(locked, x_terms=xt), None, duration=1.0).to_pandas()
            for xt in (False, True)]
    np.testing.assert_allclose(runs[0].to_numpy(), runs[1].to_numpy(), rtol=0, atol=1e-9)


def test_the_table_has_coefficients_only_with_the_option(osu) -> None:
    off = _with(osu, x_terms=False).compile().tables.psp
    on = _with(osu, x_terms=True).compile().tables.psp
    assert not off[:, [PS_X_DN, PS_X_UP]].any()
    # Two dancers on the OSU line (active and passive): each has an entry and an exit span.
    assert np.count_nonzero(on[:, PS_X_DN]) == 2
    assert np.count_nonzero(on[:, PS_X_UP]) == 2


def test_the_line_file_key(tmp_path: Path) -> None:
    text = builtin_line_path("osu").read_text(encoding="utf-8")
    assert "x_terms" not in text
    on = tmp_path / "on.toml"
    on.write_text(text.replace("[line]\n", "[line]\nx_terms = true\n", 1), encoding="utf-8")
    assert load_line(on).settings.x_terms is True
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[line]\n", "[line]\nx_terms = \"yes\"\n", 1), encoding="utf-8")
    with pytest.raises(ParameterError, match="x_terms"):
        load_line(bad)
