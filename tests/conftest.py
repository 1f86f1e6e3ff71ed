"""Hypothesis profiles. ``make test`` runs the property tests repeatably (the same examples on every machine, no
example database), so a red CI can be rerun and bisected. ``ACTDESIGN_HYPOTHESIS=explore`` draws fresh examples, with
``pytest --hypothesis-seed=N`` to pick them: use it to hunt for new failures, then pin each one as an ``@example``."""

import fnmatch
import os

import pytest
from hypothesis import settings

settings.register_profile("repeatable", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False, database=None)
settings.load_profile(os.environ.get("ACTDESIGN_HYPOTHESIS", "repeatable"))


#: The slow tier (``make test-slow``; ``make test`` runs the rest, CI runs both): cross-checks against brute-force
#: grids and multi-start IPOPT references, tests of real processes that must run for a while (signals, crashes,
#: concurrent writers, clusters, notebooks), and most tests through a real ``actdesign`` process (each pays about 5 s
#: of start-up; the fast tier keeps a few, and the in-process twins of the refusal cases). Each took about 4 s or
#: more, or is the second half of a sample of random problems whose first half the fast tier runs.
SLOW = (
    "tests/test_paper_claims.py::test_demo_prints_the_table_and_writes_every_figure",
    "tests/test_optimize_pareto.py::test_random_fronts_match_ipopt*",
    "tests/test_optimize_pareto.py::test_spatial_front_with_a_paper_ellipsoid_term_matches_ipopt",
    "tests/test_optimize_convex.py::test_mvie_volume_matches_refined_grid",
    "tests/test_optimize_convex.py::test_joint_that_does_not_move_the_tip_must_be_held*",
    "tests/test_optimize_convex.py::test_combined_objective_of_a_spatial_arm_matches_ipopt",
    "tests/test_optimize_convex.py::test_redundant_arm_preimage*",
    "tests/test_optimize_convex.py::test_parallel_generators_in_3d*",
    "tests/test_optimize_convex.py::test_gravity_and_pull_only_muscles_with_ties*",
    "tests/test_optimize_convex.py::test_convex_optimum_matches_refined_grid[[]MFE-polytope-support-mean-*",
    "tests/test_optimize_convex.py::test_convex_optimum_matches_refined_grid[[]MFE-polytope-w_m-mean-worst-failure-*",
    "tests/test_optimize_convex.py::test_combined_objective_matches_refined_grid[[]ell-min+ell-geomean-*",
    "tests/test_optimize_convex.py::test_combined_objective_matches_refined_grid[[]ell-mean+poly-mean-*",
    "tests/test_optimize_nlp.py::test_isotropy_of_free_limits_needs_lower_bounds",
    "tests/test_numerical_edges.py::test_optimal_split_is_invariant_under_units*",
    "tests/test_numerical_edges.py::test_batch_of_processes_marks_a_failed_study_and_goes_on",
    "tests/test_determinism.py::*",
    "tests/test_batch.py::test_sigkill_mid_batch_then_rerun",
    "tests/test_batch.py::test_dask_local_cluster_gives_the_same_bytes",
    "tests/test_hostile_inputs.py::test_bounded_memory*",
    "tests/test_notebooks.py::*",
    "tests/test_fuzz.py::test_random_valid_studies_run_or_fail_with_our_errors",
    "tests/test_signals.py::*",
    "tests/test_output_safety.py::test_concurrent_batches_into_one_folder_publish_complete_results",
    "tests/test_output_safety.py::test_rerun_after_sigkill_removes_the_crashed_writers_staging",
    "tests/test_study_extremes.py::*",
    "tests/test_output_safety.py::test_run_replaces_*",
    "tests/test_output_safety.py::test_run_into_*",
    "tests/test_output_safety.py::test_unwritable_*",
    "tests/test_output_safety.py::test_batch_*",
    "tests/test_output_safety.py::test_a_skip_*",
    "tests/test_hostile_inputs.py::test_case_in_a_real_process*",
    "tests/test_batch.py::test_catalogue_batch_writes_every_study_and_the_summary",
    "tests/test_batch.py::test_rerun_skips_current_results",
    "tests/test_batch.py::test_failing_study_does_not_stop_the_others",
    "tests/test_fuzz.py::test_invalid_mutations_are_refused_in_one_line",
    "tests/test_cli.py::test_console_script_exit_code_and_no_traceback",
    "tests/test_pareto_robust.py::test_issue_case_front_over_free_moment_arms*",  # the study run covers it fast
    "tests/test_optimize_nlp.py::test_failure_polytope_wv_matches_a_refined_grid[[]mean[]]",
    "tests/test_optimize_convex.py::test_combined_objective_matches_refined_grid[[]poly-min+support-*",
    "tests/test_section.py::test_exact_at_7_joints_20_pull_only_actuators",
    "tests/test_study_decision.py::test_fair_reference_is_the_conventional_arm_optimised_on_the_same_budget",
    "tests/test_velocity_scale.py::test_supports_and_vertices_are_exact[[]30[]]",
    "tests/test_optimize_nlp.py::test_failure_polytope_wv_matches_a_refined_grid*",
    "tests/test_optimize_nlp.py::test_optimal_split_does_not_depend_on_units[[]MFE-ellipsoid-w_r-mean-*",
    # the first eight random problems stay in the fast tier; CI runs all sixteen
    *(f"tests/test_fast_convex.py::test_fast_optimum_matches_the_cvxpy_formulation[[]{seed}[]]"
      for seed in range(8, 16)),
    "tests/test_section.py::test_exact_at_7_joints_heavier*",
)


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: the slow tier (make test-slow), see conftest.SLOW")


@pytest.hookimpl(tryfirst=True)  # before xdist's own hook, which reads the groups
def pytest_collection_modifyitems(config, items):
    """Mark the slow tier (:data:`SLOW`). Tests that share work run on one xdist worker (``--dist loadgroup``), so
    the work is done once: the tests of one problem on several solvers (a ``solver`` parameter; their brute-force
    reference, grid_reference.grid_then_refine), and the tests of a module-scoped fixture (a study run once
    for several tests)."""
    for item in items:
        if any(fnmatch.fnmatchcase(item.nodeid, pattern) for pattern in SLOW):
            item.add_marker(pytest.mark.slow)
        params = getattr(getattr(item, "callspec", None), "params", {})
        if "solver" in params:
            rest = "-".join(f"{k}={v!r}" for k, v in sorted(params.items()) if k != "solver")
            name = f"{item.module.__name__}.{item.originalname}.{rest}"
        else:
            info = getattr(item, "_fixtureinfo", None)  # a test function's fixtures (pytest's own record of them)
            shared = sorted(n for n, defs in (info.name2fixturedefs.items() if info else ())
                            if defs and defs[-1].scope == "module")
            if not shared:
                continue
            name = f"{item.module.__name__}.{shared[0]}"
        item.add_marker(pytest.mark.xdist_group("".join(c if c.isalnum() else "_" for c in name)))
