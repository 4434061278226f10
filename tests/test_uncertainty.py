"""Error bands (sweepib.analysis.uncertainty) against manufactured ladders of
known order and limit, and confidence intervals against synthetic series of
known mean."""
import math

import numpy as np
import pytest

from sweepib.analysis.uncertainty import (SAFETY_THREE, combine, gci, mean_ci, member_halfwidth, members_needed,
                                          t975)


@pytest.mark.parametrize("p", [1.0, 1.5, 2.0])
@pytest.mark.parametrize("h", [(1.0, 1.5, 2.0), (1.0, 1.5, 2.25), (1.0, 1.3, 2.0)])
def test_gci_recovers_the_order_and_limit_of_a_manufactured_ladder(p, h):
    f0, c = 2.5, 0.4
    f = [f0 + c * x ** p for x in h]
    band = gci(h[::-1], f[::-1])               # any order of the levels
    assert band.order == pytest.approx(p, rel=1e-8)
    assert band.extrapolated == pytest.approx(f0, rel=1e-10)
    assert band.value == f[0]
    # the band is Fs times the fine grid's true error, so it holds the limit
    assert band.error == pytest.approx(SAFETY_THREE * abs(f[0] - f0), rel=1e-8)
    assert abs(band.value - f0) < band.error
    assert band.kind == "GCI, three levels, observed order"


def test_gci_two_levels_use_the_measured_order_with_the_larger_safety_factor():
    f0, c, p = 1.0, -0.2, 1.0
    f = [f0 + c * x ** p for x in (1.0, 2.0)]
    band = gci((1.0, 2.0), f, order=p)
    assert band.error == pytest.approx(3.0 * abs(f[0] - f0))
    assert band.extrapolated == pytest.approx(f0)
    assert math.isnan(gci((1.0, 2.0), f).error)       # no order, no band


def test_gci_oscillatory_and_diverging_ladders_say_so():
    osc = gci((1, 1.5, 2), (1.0, 1.2, 0.9))
    assert "oscillatory" in osc.kind and osc.error == pytest.approx(0.3)
    div = gci((1, 1.5, 2), (1.0, 1.5, 1.6))            # the finer step changes more
    assert "diverges" in div.kind and div.order == 0.5
    assert math.isnan(gci((1, 2, 3), (1.0, math.nan, math.nan)).error)
    assert gci((1, 2, 3), (math.nan,) * 3).kind == "no level finished"


def test_t_quantiles_match_known_values():
    assert t975(1) == pytest.approx(12.706, abs=1e-3)
    assert t975(4) == pytest.approx(2.776, abs=1e-3)
    assert t975(40) == pytest.approx(2.021, abs=2e-3)
    assert t975(1e6) == pytest.approx(1.95996, abs=1e-4)
    assert t975(2.5) == pytest.approx(0.5 * (4.303 + 3.182))


def _ar1(rng, n, phi, mean):
    e = rng.standard_normal(n)
    x = np.empty(n)
    x[0] = e[0] / math.sqrt(1 - phi ** 2)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return mean + x


def test_the_correlated_interval_covers_the_mean_of_ar1_series_and_the_naive_one_does_not():
    """2000 AR(1) series (phi 0.6, 400 values): the AR(1)-corrected 95 %
    interval holds the true mean in 95 % +- 2.5 % of them (binomial sd 0.5 %,
    plus the bias of estimating r1); the interval that ignores the correlation
    holds it far less often (its variance is off by (1 + phi)/(1 - phi) = 4)."""
    rng = np.random.default_rng(7)
    hits = naive = 0
    for _ in range(2000):
        x = _ar1(rng, 400, 0.6, 3.0)
        m, w, n_eff = mean_ci(x, correlated=True)
        hits += abs(m - 3.0) <= w
        m0, w0, _ = mean_ci(x)
        naive += abs(m0 - 3.0) <= w0
    assert 0.925 <= hits / 2000 <= 0.975
    assert naive / 2000 < 0.75


def test_member_prediction_band_covers_a_new_member():
    """For normal members the t prediction interval is exact: 95 % +- 1.5 %
    (3 binomial sd of 4000 trials) of new members fall inside."""
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(4000):
        x = rng.normal(1.0, 0.2, 4)
        hits += abs(rng.normal(1.0, 0.2) - x.mean()) <= member_halfwidth(x)
    assert 0.935 <= hits / 4000 <= 0.965


def test_combine_is_quadrature():
    assert combine(3.0, 4.0) == 5.0
    assert math.isnan(combine(1.0, math.nan))


def test_members_are_added_until_their_band_is_within_tolerance():
    """members_needed adds ``add`` members at a time and stops at the first
    count whose prediction half-width (relative to max(|mean|, 0.1)) is
    within tolerance: found by scanning the counts 3, 5, 7, 9 of a fixed
    normal sample; a loose tolerance stops at the first 3, a tight one runs all 9."""
    rng = np.random.default_rng(3)
    x = list(1.0 + 0.02 * rng.standard_normal(9))
    rel = {n: member_halfwidth(x[:n]) / max(abs(np.mean(x[:n])), 0.1) for n in (3, 5, 7, 9)}
    kw = dict(first=3, add=2, most=9)
    tol = min(rel[5], rel[7], rel[9])
    expected = next(n for n in (3, 5, 7, 9) if rel[n] <= tol)
    assert rel[3] > tol   # (the sample calls for more than the first three)
    assert members_needed(x, tolerance=tol, **kw) == expected
    assert members_needed(x, tolerance=1.01 * rel[3], **kw) == 3
    assert members_needed(x, tolerance=1e-6, **kw) == 9
    # a member not run yet holds the count where it is; a failed one (NaN) counts as finished
    assert members_needed(x[:3] + [None], tolerance=1e-6, **kw) == 5
    assert members_needed(x[:5] + [None], tolerance=1e-6, **kw) == 7   # (its 6th and 7th are called for)
    assert members_needed([1.0, math.nan, 1.5], tolerance=1e-6, first=3, add=1, most=4) == 4
    # the band is relative to max(|mean|, 0.1): members near 0 are held to 0.1 x tolerance, not 0
    assert members_needed([0.001, -0.001, 0.0005], tolerance=0.5, first=3, add=1, most=5) == 3
