import numpy as np
import pytest

from modaltool.errors import InputError
from modaltool.units import G0, LBF, convert_frf_form, parse_sensitivity, parse_unit, to_si


class TestParseUnit:
    @pytest.mark.parametrize("unit,quantity,factor", [
        ("N", "force", 1.0), ("kN", "force", 1e3), ("lbf", "force", 4.4482216152605),
        ("m/s^2", "acceleration", 1.0), ("m/s²", "acceleration", 1.0), ("g", "acceleration", 9.80665),
        ("mm/s^2", "acceleration", 1e-3), ("m/s", "velocity", 1.0), ("mm/s", "velocity", 1e-3),
        ("m", "displacement", 1.0), ("mm", "displacement", 1e-3), ("um", "displacement", 1e-6),
        ("µm", "displacement", 1e-6), ("V", "voltage", 1.0), ("mV", "voltage", 1e-3),
    ])
    def test_known(self, unit, quantity, factor):
        q, f = parse_unit(unit)
        assert q == quantity
        assert f == pytest.approx(factor, rel=1e-15)

    def test_empty_is_si_of_default(self):
        assert parse_unit("", default="force") == ("force", 1.0)
        assert parse_unit(None, default="acceleration") == ("acceleration", 1.0)

    def test_empty_without_default(self):
        with pytest.raises(InputError, match="no unit"):
            parse_unit("")

    def test_unknown(self):
        with pytest.raises(InputError, match="unknown unit 'furlong'.*use one of"):
            parse_unit("furlong")


class TestSensitivity:
    def test_mv_per_n(self):
        q, s = parse_sensitivity("2.25 mV/N")
        assert q == "force" and s == pytest.approx(2.25e-3)

    def test_mv_per_g(self):
        q, s = parse_sensitivity("100 mV/g")
        assert q == "acceleration" and s == pytest.approx(0.1 / G0)

    def test_volt_channel_converted(self):
        # 1 V from a 100 mV/g accelerometer is 10 g
        x, q = to_si([1.0], "V", default="acceleration", sensitivity="100 mV/g")
        assert q == "acceleration"
        assert x[0] == pytest.approx(10 * G0, rel=1e-12)

    def test_lbf_to_n(self):
        x, q = to_si([2.0], "lbf", default="force")
        assert x[0] == pytest.approx(2 * LBF) and q == "force"

    @pytest.mark.parametrize("text,msg", [("fast", "cannot read"), ("2 N/N", "not in volts"),
                                          ("-1 mV/N", "positive")])
    def test_bad(self, text, msg):
        with pytest.raises(InputError, match=msg):
            parse_sensitivity(text)

    def test_volts_without_sensitivity(self):
        with pytest.raises(InputError, match="no sensitivity"):
            to_si([1.0], "mV", default="force")


class TestFRFForms:
    def test_accelerance_to_receptance_is_minus_one_over_omega_squared(self):
        f = np.array([1.0, 10.0])
        H = convert_frf_form(np.ones(2), f, "accelerance", "receptance")
        np.testing.assert_allclose(H, -1 / (2 * np.pi * f) ** 2, rtol=1e-14)

    def test_mobility_round_trip(self):
        f = np.array([3.0, 7.0])
        A = np.array([1 + 2j, -3j])
        V = convert_frf_form(A, f, "accelerance", "mobility")
        np.testing.assert_allclose(V, A / (2j * np.pi * f), rtol=1e-14)
        np.testing.assert_allclose(convert_frf_form(V, f, "mobility", "accelerance"), A, rtol=1e-14)

    def test_bad_form_and_dc(self):
        with pytest.raises(InputError, match="`target` must be one of"):
            convert_frf_form(np.ones(1), [1.0], "accelerance", "compliance")
        with pytest.raises(InputError, match="non-zero"):
            convert_frf_form(np.ones(2), [0.0, 1.0], "accelerance", "mobility")
