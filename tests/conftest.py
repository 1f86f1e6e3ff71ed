"""Hypothesis profiles. ``make test`` runs the property tests repeatably (the same examples on every machine, no
example database), so a red CI can be rerun and bisected. ``ACTDESIGN_HYPOTHESIS=explore`` draws fresh examples, with
``pytest --hypothesis-seed=N`` to pick them: use it to hunt for new failures, then pin each one as an ``@example``."""

import os

from hypothesis import settings

settings.register_profile("repeatable", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False, database=None)
settings.load_profile(os.environ.get("ACTDESIGN_HYPOTHESIS", "repeatable"))
