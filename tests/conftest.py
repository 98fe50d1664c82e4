"""Hypothesis profile ``ci``: ``make test`` runs it (derandomized: the same examples on every
run, so CI's verdict does not depend on the draw). A plain ``pytest`` explores new examples
on every run, hypothesis's default: run it to look for counterexamples."""

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
