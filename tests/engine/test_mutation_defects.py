"""The mutation check's defects (benchmarks/mutants.py) still apply to the code they are written against.

Each defect is an exact replacement that must occur once in its file; the check refuses a defect that no
longer matches before any test runs, but it is run by hand (about an hour), so a pattern that the code moved
away from would only be found then. This test finds it at once.
"""

from dataclasses import replace

from benchmarks import mutants


def test_every_defect_matches_its_file_exactly_once():
    assert mutants.check_defects(mutants.DEFECTS) == []


def test_a_defect_whose_pattern_moved_is_reported():
    first = mutants.DEFECTS[0]
    moved = replace(first, old=first.old + "/* not in the file */")
    assert mutants.check_defects([moved]) == [f"{moved.name}: its pattern occurs 0 times in {moved.path}, not once"]
