import math

import pytest

from rlrws.common.display import GREEN, RED, YELLOW, warning_color, warning_cue, warning_diameter


@pytest.mark.parametrize(
    ("value", "color"),
    [
        (-20.0, GREEN),
        (-0.5, GREEN),
        (0.0, GREEN),
        (9.99, GREEN),
        (10.0, YELLOW),
        (35.0, YELLOW),
        (60.0, YELLOW),
        (60.01, RED),
        (100.0, RED),
    ],
)
def test_colour_bands_follow_table_1(value: float, color: str) -> None:
    assert warning_color(value) == color
    assert warning_cue(value).color == color


def test_diameter_grows_with_the_value_over_the_whole_range() -> None:
    values = [-20.0, -5.0, 0.0, 9.0, 10.0, 30.0, 60.0, 61.0, 100.0]
    diameters = [warning_diameter(v) for v in values]
    assert all(b > a for a, b in zip(diameters, diameters[1:], strict=False))
    assert diameters[0] > 0.0
    assert diameters[-1] == pytest.approx(1.0)


def test_diameter_is_clipped_outside_the_warning_range() -> None:
    assert warning_diameter(500.0) == warning_diameter(100.0)
    assert warning_diameter(-80.0) == warning_diameter(-20.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_value_is_a_clear_error(bad: float) -> None:
    with pytest.raises(ValueError, match="finite"):
        warning_cue(bad)


def test_the_browser_palette_names_every_band_and_no_advice_is_not_a_colour() -> None:
    from rlrws.common.display import CUE_JS, CUE_RGB, GREEN, NO_COLOR, RED, YELLOW, cue_js_config

    config = cue_js_config()
    assert set(config["rgb"]) == {GREEN, YELLOW, RED}
    assert NO_COLOR not in config["rgb"] and config["no_color"] == NO_COLOR
    assert len(set(CUE_RGB.values())) == 3  # no two bands share a screen colour
    assert "RlrwsCue" in CUE_JS.read_text(encoding="utf-8")
