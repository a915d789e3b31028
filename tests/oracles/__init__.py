"""Independent NumPy re-implementations that exist only to check the product.

Each oracle is written again from the paper's equations, not from the code it
checks: it shares with the product only configuration data (``ControllerConfig``,
``FuzzyConfig``, ``Reference``, ``LeaderConfig``, ``Scenario``), the generated
model functions where a test says so, and the angle wrap of
:mod:`runtime.base.angles`.

- :mod:`~tests.oracles.fuzzy`: the fuzzy basis ``xi`` and ``d_hat`` (eq. 11-13);
- :mod:`~tests.oracles.controller`: the follower's controller step (eq. 13, 16,
  19-21), checking :func:`runtime.control.sliding_mode.controller_step_function` and the
  exported C;
- :mod:`~tests.oracles.leader`: the leader's reference unicycle and tracker,
  checking :func:`runtime.control.leader.leader_control_function` and
  :func:`runtime.control.leader.reference_step_function`;
- :mod:`~tests.oracles.plant`: eq. (3) by hand and RK4 with the inputs held;
- :mod:`~tests.oracles.loop`: the whole closed loop period by period, checking
  :func:`runtime.sim.simulate.simulate`.
"""
