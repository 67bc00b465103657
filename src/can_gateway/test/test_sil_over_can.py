"""SIL over CAN (issue 8, last "Done when" bullet): HOOK, waits for the plant simulator's core.

Recipe, all in one process on python-can's ``virtual`` interface:

1. ``chan = "sil_over_can"``; the plant side: ``port = CanTestbedPort(can.Bus(interface="virtual",
   channel=chan))`` (``can_gateway.testbed_emulator``).
2. Every plant step ``t`` (simulation seconds): ``cmds = port.step(t, sensors)`` with ``sensors`` the
   plant's SI outputs ``{"N_e", "T_e", "N_tc", "p_im", "T_im", "lambda", "NOx", "opacity", "T_em",
   "M_wb"}``; feed ``cmds.get("cmd", 0.0)`` [V] to the EM input and ``cmds.get("M_req")`` [N*m]
   (or ``waterbrake_bridge.profile.setpoint(profile, t, N_e)`` directly) to the brake.
3. ROS side in the ``ros`` harness: ``CanGatewayNode`` with ``channel=chan``, the virtual sensor and
   the controller nodes; the bridge with ``profile_file=exp1_steps.yaml`` (or the pure profile).
4. Record ``/sim/lambda_cylinder`` and compare with the topic-only SIL of the same profile:
   RMS difference < 2 % of the mean.

Expected deviation sources: CAN quantisation (p_im 2 kPa, T_e 0.125 % of T_ref, N_tc 4 rpm) and
the frames' cycle times (IC1/TC 50 ms, EEC1 20 ms).
"""

import importlib.util

import pytest


def test_sil_over_can_matches_topic_only_sil():
    try:
        spec = importlib.util.find_spec("lambda_plant_sim.plant")
    except ModuleNotFoundError:
        spec = None
    if spec is None:
        pytest.skip(
            "needs the plant simulator's pure core (lambda_plant_sim, plant issue); recipe in the docstring"
        )
    pytest.skip(
        "plant core present: wire the recipe of this module's docstring (coordinator / plant developer)"
    )
