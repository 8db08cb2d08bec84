"""The paper's Table 2 from Python (Sebghati & HosseinNia, P-621.1CD).

Reference values and tolerances as the Rust tests assert them
(tests/reference/README.md): the paper's printed digits with half a unit of the last
digit, and the method values of docs/method.md §3 to 4–5 digits.
"""

import resetshape


def test_robust_linear_design_reproduces_table2(p621_design):
    lin = p621_design.linear
    # Paper Table 2 (printed digits): KP* 0.1303, fc 220 / 376 Hz, PM 70° / 60°.
    assert abs(lin.kp - 0.1303) < 5e-5
    assert abs(lin.fc_hz.nominal - 220.0) < 0.5
    assert abs(lin.fc_hz.worst - 376.0) < 0.5
    assert abs(lin.pm_deg.nominal - 70.0) < 0.5
    # Proposition 1 puts fc(κ̄) at fB, where the phase is exactly −180° + φm.
    assert abs(lin.pm_deg.worst - 60.0) < 1e-6
    # docs/method.md §3: fb 75.3, fB 376.0 Hz, κ bound 4.82, KP* 0.13027,
    # fc 219.99 / 375.98 Hz, PM 69.89°.
    assert abs(lin.f_b_hz - 75.3) < 0.05
    assert abs(lin.f_B_hz - 376.0) < 0.05
    assert abs(lin.kappa_bound - 4.82) < 0.005
    assert abs(lin.kp - 0.13027) < 1.5e-5
    assert abs(lin.fc_hz.nominal - 219.99) < 0.015
    assert abs(lin.fc_hz.worst - 375.98) < 0.015
    assert abs(lin.pm_deg.nominal - 69.89) < 0.01
    assert lin.robust is True
    assert lin.pm_deg_min_over_kappa >= 60.0 - 1e-6
    assert lin.pm_deg_max_over_kappa <= 71.0


def test_papers_cglp_reproduces_table2(p621_design):
    c = p621_design.cglp
    assert (c.fr_hz, c.ff_hz, c.gamma) == (324.0, 4206.0, 0.3)
    # α = sqrt(1 + (4·0.7/(1.3π))²) = 1.2125 (paper prints 1.21).
    assert abs(c.alpha - 1.2125) < 1e-4
    # Paper Table 2: 𝒦P* 0.1645 (two units of the printed digit, as the Rust test),
    # 𝒻c 269 / 441 Hz, PM 69° / 60° (half a unit of the printed digit).
    assert abs(c.kp - 0.1645) < 2e-4
    assert abs(c.fc_hz.nominal - 269.0) < 0.5
    assert abs(c.fc_hz.worst - 441.0) < 0.5
    assert abs(c.pm_deg.nominal - 69.0) < 0.5
    assert abs(c.pm_deg.worst - 60.0) < 0.5
    assert c.robust is True
    assert c.kp_from == "proposition1_sidf"
    # Section 5: +22.3 % robust bandwidth over the linear design.
    gain = c.fc_hz.nominal / p621_design.linear.fc_hz.nominal - 1.0
    assert abs(gain - 0.223) < 0.01


def test_nonrobust_linear_loop_has_the_cglp_bandwidth_and_violates_the_band(p621_design):
    n = p621_design.nonrobust_linear
    c = p621_design.cglp
    assert abs(n.fc_hz.nominal / c.fc_hz.nominal - 1.0) < 1e-9
    assert n.robust is False
    assert n.pm_deg_min_over_kappa < 60.0


def test_the_papers_cglp_is_certified_stable(p621_design):
    s = p621_design.cglp.stability
    assert s.base_linear_stable is True
    assert s.h_beta_feasible is True
    assert s.theta_n_certified is True


def test_table_text_is_the_cli_table(p621_design):
    t = p621_design.table
    assert "Robust linear design (Proposition 1)" in t
    assert str(p621_design) == t


def test_the_built_in_problem_carries_the_tuned_comparison_as_the_cli_does(p621_design):
    # `resetshape design` without a configuration writes the report, which adds the
    # tool's own tuned CgLp (docs/method.md §6: fc(1) ≈ 285 Hz with γ 0.3).
    t = p621_design.cglp_tuned
    assert t is not None
    assert t.fc_hz.nominal >= 280.0
    assert t.robust is True


def test_a_configuration_has_no_tuned_comparison_unless_asked(repo):
    p = resetshape.Problem.from_toml(repo / "configs" / "p621.toml")
    d = resetshape.design(p)
    assert d.cglp_tuned is None
    assert "cglp_tuned_for_comparison" not in d.to_dict()
