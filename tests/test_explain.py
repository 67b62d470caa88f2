"""The verdict's wording says where each number comes from: a fitted ratio to a sheet value is fitted, a
value read from the rig sheet is labelled so."""
from impactdamper.runtime.candidates import explain


def test_a_fitted_ratio_to_the_sheet_is_not_called_a_sheet_value():
    text = explain("clearance_asymmetry", {"clearance_m": 0.0298, "clearance_over_sheet": 1.142},
                   {"clearance_m": 1e-4, "clearance_over_sheet": 0.004})
    assert "from the rig sheet" not in text
    assert "Fitted: clearance_m = 0.0298 +- 0.0001, clearance_over_sheet = 1.142 +- 0.004." in text


def test_a_value_read_from_the_sheet_is_labelled_so():
    text = explain("stick_slip", {"belt_speed_m_per_s": 4.6e-5, "belt_speed_sheet_m_per_s": 4.2e-5},
                   {"belt_speed_m_per_s": 2e-7})
    assert "Fitted: belt_speed_m_per_s = 4.6e-05 +- 2e-07; from the rig sheet: belt_speed_sheet_m_per_s = 4.2e-05" in text
