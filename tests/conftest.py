"""Tests left out of `make test` (CI: 15 minutes on two cores) and run by `make test-slow`: each diagnoses
a recording (most of them blind-catalogue ones) for twenty seconds or more (`make catalogue` diagnoses the
tune halves most of them come from, without these tests' checks). Durations measured with --durations on the 2-core CI machine (2026-12-23)."""
from pathlib import Path

import pytest

SLOW = {  # node id: seconds
    "test_contact_two_signatures.py::test_a_contact_the_shape_shows_weakly_in_one_half_is_named": 40,
    "test_free_flight_law_frequency.py::test_a_drag_on_an_accelerometer_is_not_given_a_spring_law": 37,
    "test_simulation_check.py::test_a_clean_recording_whose_named_law_blows_up_in_simulation_is_none": 60,
    "test_null_gains.py::test_a_clean_accelerometer_is_not_named_by_its_replicates": 55,
    "test_null_gains.py::test_a_restitution_curve_below_the_misfit_limit_is_named_against_its_replicates": 75,
    "test_accelerometer_free_flight.py::test_impulse_width_tells_a_contact_from_a_rigid_impact": 145,
    "test_stick_phases.py::test_accelerometer_stick_slip_with_a_damper_is_named": 98,
    "test_stick_phases.py::test_stick_fraction_is_the_simulators[2112]": 84,
    "test_candidates_forms.py::test_the_slowest_node_does_not_decide_whether_a_curve_is_a_restitution_law": 76,
    "test_rival_effects.py::test_the_simulators_effect_is_the_one_that_adds_beside_its_rival[120-restitution_velocity]": 75,
    "test_rival_effects.py::test_a_rival_taking_up_a_sliver_beside_a_strong_law_does_not_hide_it": 68,
    "test_accelerometer_free_flight.py::test_with_the_noise_level_only_a_lower_bound_noise_is_not_taken_for_impacts": 56,
    "test_accelerometer_free_flight.py::test_detections_without_a_jump_are_dropped_and_no_impact_with_them": 54,
    "test_friction_prior.py::test_an_even_spring_law_is_named_with_the_sheets_friction": 50,
    "test_impacts_seen.py::test_a_guides_drag_is_named_by_its_gain_where_every_impact_is_seen[2028]": 47,
    "test_rival_effects.py::test_a_guides_drag_adds_beside_a_clearance_that_also_takes_it_up": 46,
    "test_gap_search.py::test_dense_impacts_missed_by_the_local_windows_are_found_in_the_gaps": 44,
    "test_gap_search.py::test_the_flights_own_frequency_is_fitted_where_the_sheet_is_wrong": 45,
    "test_gap_search.py::test_a_fitted_frequency_that_fits_the_gaps_no_better_than_the_sheets_is_not_used": 40,
    "test_impacts_seen.py::test_a_drag_that_thins_the_impacts_is_named_though_fewer_are_found_than_simulated": 70,
    "test_free_flight_noise.py::test_the_free_flight_noise_does_not_depend_on_the_noise_draw": 60,
    # and the blind seeds' half-minute tests, so that the rest fits CI's 15 minutes (a fresh clone's .ci/run
    # took 18 min with the twelve above left out: pytest 15.7 min, its numba kernels compiled cold)
    "test_impacts_seen.py::test_a_guides_drag_is_named_by_its_gain_where_every_impact_is_seen[2076]": 43,
    "test_rival_effects.py::test_the_simulators_effect_is_the_one_that_adds_beside_its_rival[2130-clearance_asymmetry]": 41,
    "test_accelerometer_free_flight.py::test_accelerometer_impacts_are_the_true_ones_and_rebuild_the_flights": 37,
    "test_rival_effects.py::test_a_viscous_drag_is_fitted_as_one[2028]": 33,
    "test_accelerometer_free_flight.py::test_a_detection_without_a_jump_is_not_taken_for_a_spike": 33,
    "test_stick_phases.py::test_stick_fraction_is_the_simulators[100]": 29,
    "test_stick_phases.py::test_sticking_confirmed_by_the_belt_speed_is_named_without_a_damper": 30,
    "test_gap_search.py::test_at_ordinary_noise_the_gaps_give_impacts_and_almost_nothing_else": 28,
    "test_accelerometer_free_flight.py::test_free_flight_windows_hold_no_impact_and_omega_is_the_rigs": 25,
    "test_rival_effects.py::test_a_viscous_drag_is_fitted_as_one[60]": 24,
    # and six of 20-32 s (--durations, 2026-12-24): a fresh clone's .ci/run had taken 14.6 min with the rest
    "test_simulation_check.py::test_damper_baseline_simulation_reproduces_a_clean_recording": 32,
    "test_candidates_forms.py::test_a_cliff_in_the_restitution_is_not_taken_for_a_restitution_law": 31,
    "test_gap_search.py::test_what_the_gaps_add_to_a_clean_recording_are_impacts[2088]": 27,
    "test_impulse_shape.py::test_a_skewed_contact_is_measured_with_its_duration": 23,
    "test_diagnose.py::test_a_contradicted_effect_is_not_named_and_the_verdict_is_decided_again": 22,
    "test_accelerometer_free_flight.py::test_test_functions_shorten_to_fit_between_dense_impacts": 20,
    # diagnosed in 38-50 s by blind_evaluate on the tune half (2026-12-24)
    "test_impacts_seen.py::test_a_spring_law_is_named_below_the_misfit_limit_where_impacts_are_mostly_seen[2100]": 50,
    "test_impacts_seen.py::test_a_spring_law_is_named_below_the_misfit_limit_where_impacts_are_mostly_seen[2102]": 38,
    # and eight of 10-35 s (--durations of a fresh clone's .ci/run, 2026-12-24): that run took 14.9 min in all
    "test_bad_input.py::test_drop_bad_rows_skips_and_warns": 35,
    "test_design.py::test_optimiser_finds_the_brute_force_optimum": 29,
    "test_candidates_forms.py::test_power_law_restitution_is_recovered": 18,
    "test_rig_sheet.py::test_attractors_and_continuation_in_si": 16,
    "test_bad_input.py::test_failed_run_keeps_the_good_earlier_result": 14,
    "test_cli_forgiving.py::test_progress_has_no_carriage_return_off_a_terminal": 13,
    "test_recording_writer.py::test_diagnose_calls_the_models_own_recording_clean_and_says_where_each_value_comes_from": 10,
    "test_blind_catalogue.py::test_generator_is_deterministic_and_keeps_the_truth_off_the_sheet": 10,
    # diagnosed in 19 s by blind_evaluate (2026-12-24)
    "test_rival_effects.py::test_a_short_clearance_is_not_named_a_restitution_by_its_slowest_node": 19,
    # blind seeds diagnosed whole (2026-12-24)
    "test_contact_impact_law.py::test_a_contact_the_shape_cannot_see_is_not_named_a_clearance": 60,
    "test_stick_phases.py::test_a_stick_slip_whose_stick_model_gains_nothing_is_named_by_its_belt_speed[52]": 20,
    # blind seeds diagnosed whole (2026-12-25; 22 s with blind_evaluate beside it)
    "test_impacts_seen.py::test_without_a_damper_a_weak_spring_is_named_and_a_clean_recording_is_not[5505]": 22,
    "test_null_gains.py::test_a_guides_drag_is_judged_on_the_impact_law_and_named_against_its_replicates": 60,
    "test_impacts_seen.py::test_a_long_contact_whose_halves_differ_is_named_by_its_shape": 35,
    "test_stick_phases.py::test_a_stick_slip_whose_stick_model_gains_nothing_is_named_by_its_belt_speed[5515]": 30,
}


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: ten seconds or more; run by `make test-slow`, not by `make test`")


def pytest_collection_modifyitems(config, items):
    found = set()
    for item in items:
        key = item.nodeid.split("tests/")[-1]
        if key in SLOW:
            item.add_marker(pytest.mark.slow)
            found.add(key)
    # on a whole-suite run every name in SLOW must be a test (a renamed test would silently go back to CI)
    files = {item.nodeid.split("::")[0].split("/")[-1] for item in items}
    whole = files == {f.name for f in Path(__file__).parent.glob("test_*.py")} and not config.getoption("-k")
    if whole and found != set(SLOW):
        raise pytest.UsageError(f"conftest.SLOW names tests that do not exist: {sorted(set(SLOW) - found)}")
