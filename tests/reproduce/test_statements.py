"""The statement tables are complete for numbers checked by hand against the papers' texts; verdicts on hand values."""

from types import SimpleNamespace as P

import pytest

from gearsym.reproduce import paper
from gearsym.reproduce.framework import CLOSE, MATCH, NO_MATCH, NOT_COMPUTED, Ours, judge, resolution
from gearsym.reproduce.measures import jumps, nearest_run, unstable_runs
from gearsym.reproduce.study import error_of

# Read off the texts by hand (../shared/seeds/000_*.txt is Aihara & Sakamoto, 001_*.txt Huang & Xiong):
# statement id -> the paper's printed value.
AIHARA_BY_HAND = {
    "A4.1-main-unstable": ("1.06", "1.415"),   # "Unstable solutions appear in the main resonance in the range 1.06-1.415"
    "A4.1-ratio": "1.43",                      # "exceeds that of the main resonance by approximately 1.43 times"
    "A4.1-sub-unstable": ("1.106", "1.38"),
    "A4.1-rho": "0.0227",                      # Fig. 4, omega = 1.3
    "A4.2-ratio": "1.28",
    "A4.2-main-unstable": ("1.113", "1.413"),
    "A4.2-sub-unstable": ("1.261", "1.376"),
    "A4.2-rho": "0.0504",                      # Fig. 7, omega = 1.32
    "A4.3-ratio": "1.191",
    "A4.3-main-vs-neither": "0.593",
    "A4.3-sub-vs-neither": "0.492",
    "A4.3-small-peak": "0.263",
    "A4.3-main-unstable": ("1.161", "1.407"),
    "A3-steps": "1024",
    "A3-convergence": "1e-8",
    "A4.2-input-I_L": "20",
}
HUANG_BY_HAND = {
    "H3.1-z0.06-interval1": ("0.448", "0.464"),   # "mutates to be 2T-periodic as Omega_k reaches 0.448 ... to 0.464"
    "H3.1-z0.06-upper1": "0.446",
    "H3.1-z0.06-jump1": "0.41",
    "H3.1-z0.06-interval3": ("0.684", "0.738"),
    "H3.1-z0.06-lower2": "1.698",
    "H3.1-z0.08-interval2": ("1.026", "1.214"),
    "H3.1-z0.08-lower4": "1.33",                  # 6T at 1.33
    "H3.1-z0.10-interval2": ("0.766", "0.858"),   # 4T
    "H3.1-z0.12-interval1": ("0.75", "0.906"),
    "H3.1-z0.12-lower3": "1.602",
    "H3.1-fig7e": "chaotic",                      # Fig. 7(e), Omega_k = 0.72
    "H3.3-rho_e-unstable": "2.68",
    "H3.3-e1-chaos": "0.23",
    "H3.3-e1-4T": "0.185",
    "H3.2-rho_p-5": "period-5",
}


@pytest.mark.parametrize("key, by_hand", [("aihara2022", AIHARA_BY_HAND), ("huang2016", HUANG_BY_HAND)])
def test_the_hand_checked_statements_are_in_the_table_with_the_printed_values(key, by_hand):
    table = {s.id: s for s in paper(key).statements}
    missing = sorted(set(by_hand) - set(table))
    assert not missing
    for sid, value in by_hand.items():
        assert table[sid].value == value, sid


@pytest.mark.parametrize("key", ["aihara2022", "huang2016"])
def test_statement_ids_are_unique_and_name_jobs_of_the_paper(key):
    p = paper(key)
    ids = [s.id for s in p.statements]
    assert len(ids) == len(set(ids))
    jobs = set(p.jobs("quick")) | set(p.jobs("full"))
    for s in p.statements:
        assert set(s.jobs) <= jobs, s.id


def test_every_numbered_interval_of_huang_zeta_0_06_has_a_row():
    # the intervals "a <= Omega_k <= b" of the zeta = 0.06 paragraph, in the text's order
    printed = [("0.448", "0.464"), ("0.662", "0.682"), ("0.684", "0.738"), ("1.186", "1.37"), ("1.372", "1.638"),
               ("1.64", "1.644"), ("1.646", "1.65"), ("1.652", "1.666"), ("1.668", "1.696")]
    values = {s.value for s in paper("huang2016").statements if s.id.startswith("H3.1-z0.06-interval")}
    assert set(printed) <= values


def test_resolution_is_half_the_last_printed_digit():
    assert resolution("1.415") == pytest.approx(0.0005)
    assert resolution("20") == 0.5
    assert resolution("1e-8") == pytest.approx(0.5e-8)


def test_verdicts_on_hand_values():
    assert judge("1.06", Ours(1.064), tol=0.02).label == MATCH       # within 0.005
    assert judge("1.06", Ours(1.07), tol=0.02).label == CLOSE
    assert judge("1.06", Ours(0.818), tol=0.02).label == NO_MATCH
    assert judge("0.0227", Ours(0.0278), tol=0.25, relative=True).label == CLOSE   # 22 % off
    assert judge("0.0227", Ours(0.0306), tol=0.25, relative=True).label == NO_MATCH  # 35 % off
    assert judge(("1.06", "1.415"), Ours((1.061, 1.43)), tol=0.02).label == CLOSE  # the worse end decides
    assert judge(("1.06", "1.415"), Ours(1.2), tol=0.02).label == NO_MATCH
    assert judge("period-2", Ours("period-2"), tol=0).label == MATCH
    assert judge("chaotic", Ours("quasi-periodic"), tol=0).label == CLOSE
    assert judge("nonperiodic", Ours("chaotic"), tol=0).label == MATCH
    assert judge("period-3", Ours("chaotic"), tol=0).label == NO_MATCH
    assert judge("1.3", Ours(None, "not found"), tol=0.1).label == NO_MATCH
    assert judge("1.3", None, tol=0.1).label == NOT_COMPUTED


def test_study_errors_on_hand_values():
    assert error_of("2.0", Ours(2.5)) == pytest.approx(0.25)
    assert error_of("2.0", Ours(9.0)) == 1.0
    assert error_of(("1.0", "2.0"), Ours((1.2, 2.1))) == pytest.approx(0.2)
    assert error_of("chaotic", Ours("unresolved")) == 0.5
    assert error_of("0.5", Ours(None)) == 1.0


def test_unstable_stretches_extend_to_the_located_bifurcation_points():
    pts = [P(value=v, stable=s, label=lab) for v, s, lab in
           [(0.9, True, ""), (1.0, True, "period-doubling"), (1.1, False, ""), (1.2, False, ""),
            (1.3, True, "period-doubling"), (1.4, True, ""), (1.5, False, ""), (1.6, True, "")]]
    assert unstable_runs(P(points=pts)) == [(1.0, 1.3), (1.5, 1.5)]


def test_nearest_run_prefers_overlap_then_distance():
    spans = [(0.4, 0.5), (0.9, 1.2), (1.3, 1.4)]
    assert nearest_run(spans, (1.0, 1.1)) == (0.9, 1.2)
    assert nearest_run(spans, (1.25, 1.27)) == (1.3, 1.4)
    assert nearest_run(spans, (3.0, 3.1)) is None


def test_a_jump_is_found_between_the_points_where_the_response_steps():
    import numpy as np

    pts = [P(value=0.1 * k, samples=np.array([1.0 + 0.01 * k if k < 5 else 4.0 + 0.01 * k])) for k in range(10)]
    assert jumps(pts) == [pytest.approx(0.45)]


def test_a_steep_continuous_rise_is_not_a_jump():
    import numpy as np

    pts = [P(value=0.1 * k, samples=np.array([2.0 ** k])) for k in range(10)]   # a resonance flank
    assert jumps(pts) == []


def test_trend_words():
    from gearsym.reproduce.measures import trend

    assert trend(lambda r: [4, 2, 0, 0])({}).value == "decreasing"
    assert trend(lambda r: [4, 5, 0])({}).value == "mixed"
    assert trend(lambda r: [1, 1])({}).value == "mixed"
