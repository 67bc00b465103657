"""The gateway node on a virtual bus with the test-bed emulator: topics, commands, watchdog, STALE."""

import math
import threading
import time

import can
import pytest
from rclpy.parameter import Parameter

from can_gateway.can_gateway_node import CanGatewayNode
from can_gateway.quantities import DEFAULT_REFERENCE_TORQUE, RPM_TO_RAD_S
from can_gateway.testbed_emulator import CanTestbedPort
from lambda_common import contract
from lambda_common.diagnostics import STALE

SENSORS = {
    "N_e": 1600 * RPM_TO_RAD_S,
    "T_e": 300.0,
    "N_tc": 62000 * RPM_TO_RAD_S,
    "p_im": 1.62e5,
    "T_im": 318.0,
    "p_amb": 1.0e5,
    "lambda": 2.35,
    "NOx": 612.3,
    "O2": 13.2,
    "opacity": 4.7,
    "T_em": 87.6,
    "M_wb": 301.4,
}
LSB = {
    "N_e": 0.125 * RPM_TO_RAD_S,
    "T_e": 0.00125 * DEFAULT_REFERENCE_TORQUE,
    "N_tc": 4 * RPM_TO_RAD_S,
    "p_im": 2000.0,
    "T_im": 1.0,
    "lambda": 0.001,
    "NOx": 0.05,
    "O2": 0.000514,
    "opacity": 0.1,
    "T_em": 0.1,
    "M_wb": 0.1,
}


def test_gateway_node_round_trip_watchdog_and_stale(ros):
    chan = f"gw_node_{time.monotonic_ns()}"
    gw = ros.add(
        CanGatewayNode(
            context=ros.context,
            parameter_overrides=[
                Parameter("channel", value=chan),
                Parameter("em_watchdog_timeout", value=0.2),
                Parameter("diagnostics_period", value=0.2),
            ],
        )
    )
    port = CanTestbedPort(can.Bus(interface="virtual", channel=chan))
    probe = ros.node("gw_probe")
    got, diag = {}, {}
    lock = threading.Lock()

    def keep(key, f):
        def cb(msg):
            with lock:
                got[key] = f(msg)

        return cb

    def joints(msg):
        with lock:
            for n, v, e in zip(msg.name, msg.velocity, msg.effort, strict=True):
                got[f"joint:{n}"] = (v, e)

    for key, topic in [
        ("lambda", contract.EXHAUST_LAMBDA),
        ("NOx", contract.EXHAUST_NOX),
        ("O2", contract.EXHAUST_O2),
        ("opacity", contract.EXHAUST_OPACITY),
        ("M_wb", contract.WATERBRAKE_TORQUE),
    ]:
        probe.create_subscription(contract.msg_class(topic), topic.name, keep(key, lambda m: m.data), 50)
    probe.create_subscription(
        contract.msg_class(contract.INTAKE_PRESSURE),
        contract.INTAKE_PRESSURE.name,
        keep("p_im", lambda m: m.fluid_pressure),
        50,
    )
    probe.create_subscription(
        contract.msg_class(contract.INTAKE_TEMPERATURE),
        contract.INTAKE_TEMPERATURE.name,
        keep("T_im_degC", lambda m: m.temperature),
        50,
    )
    probe.create_subscription(
        contract.msg_class(contract.JOINT_STATES), contract.JOINT_STATES.name, joints, 50
    )

    def on_diag(msg):
        with lock:
            for st in msg.status:
                diag[st.name] = (st.level[0] if isinstance(st.level, bytes) else st.level, st.message)

    probe.create_subscription(
        contract.msg_class(contract.DIAGNOSTICS), contract.DIAGNOSTICS.name, on_diag, 50
    )
    f64 = contract.msg_class(contract.EM_COMMAND)
    pub_cmd = probe.create_publisher(f64, contract.EM_COMMAND.name, contract.qos_profile(contract.EM_COMMAND))
    pub_sp = probe.create_publisher(
        f64,
        contract.WATERBRAKE_TORQUE_SETPOINT.name,
        contract.qos_profile(contract.WATERBRAKE_TORQUE_SETPOINT),
    )
    stop_sensors, stop_cmd, done = threading.Event(), threading.Event(), threading.Event()

    def testbed():  # the emulated test bed: sensor frames at their cycle times, commands read back
        t0 = time.monotonic()
        while not done.is_set():
            if stop_sensors.is_set():
                port.poll()
            else:
                port.step(time.monotonic() - t0, SENSORS)
            time.sleep(0.005)

    def commander():
        while not stop_cmd.is_set():
            pub_cmd.publish(f64(data=0.0412))
            pub_sp.publish(f64(data=412.3))
            time.sleep(0.02)

    threads = [threading.Thread(target=testbed, daemon=True), threading.Thread(target=commander, daemon=True)]
    for t in threads:
        t.start()
    try:
        needed = {*(k for k in LSB if k not in ("N_e", "T_e", "N_tc", "T_em", "T_im")), "T_im_degC"}
        needed |= {f"joint:{j}" for j in contract.JOINT_NAMES}
        assert ros.wait_for(lambda: needed <= set(got) and "M_req" in port.commands, 15.0), set(got)
        assert ros.wait_for(lambda: port.commands.get("em_enable") == 1.0, 5.0)
        with lock:
            r = dict(got)
        eng_v, eng_e = r[f"joint:{contract.JOINT_ENGINE}"]
        em_v, em_e = r[f"joint:{contract.JOINT_ELECTRIC_MOTOR}"]
        tc_v, _ = r[f"joint:{contract.JOINT_TURBOCHARGER}"]
        assert abs(eng_v - SENSORS["N_e"]) <= LSB["N_e"] and abs(eng_e - SENSORS["T_e"]) <= LSB["T_e"]
        assert abs(em_v - SENSORS["N_e"]) <= LSB["N_e"] and abs(em_e - SENSORS["T_em"]) <= LSB["T_em"]
        assert abs(tc_v - SENSORS["N_tc"]) <= LSB["N_tc"]
        assert abs(r["T_im_degC"] - (SENSORS["T_im"] - 273.15)) <= LSB["T_im"]
        for k in ("p_im", "lambda", "NOx", "O2", "opacity", "M_wb"):
            assert abs(r[k] - SENSORS[k]) <= LSB[k], (k, r[k])
        # commands -> frames -> emulator, within one LSB
        assert abs(port.commands["cmd"] - 0.0412) <= 1e-5
        assert abs(port.commands["M_req"] - 412.3) <= 0.1

        # EM command topic stops -> zero-command frames (and the set-point is held)
        stop_cmd.set()
        assert ros.wait_for(
            lambda: port.commands.get("em_enable") == 0.0 and port.commands["cmd"] == 0.0, 5.0
        )
        assert gw.core.tx_zero > 0 and port.commands["M_req"] == pytest.approx(412.3, abs=0.1)

        # sensor frames stop -> STALE diagnostics
        stop_sensors.set()
        name = "can_gateway: signal N_e"
        assert ros.wait_for(lambda: diag.get(name, (None,))[0] == STALE, 5.0), diag.get(name)
        assert ros.wait_for(lambda: diag.get("can_gateway: signal lambda", (None,))[0] == STALE, 5.0)
        c = gw.core.counters()
        assert c["decoded"] >= 9 and c["decode_errors"] == 0 and c["tx"] > 0 and c["reconnects"] == 0

        # parameters are validated: bad values are rejected with a reason, old value kept
        res = gw.set_parameters([Parameter("reference_torque", value=-5.0)])[0]
        assert not res.successful and "reference_torque" in res.reason
        res = gw.set_parameters([Parameter("interface", value="no_such_can")])[0]
        assert not res.successful and "no_such_can" in res.reason
        assert gw.get_parameter("reference_torque").value == pytest.approx(DEFAULT_REFERENCE_TORQUE)
        assert math.isfinite(gw.core.decoder.reference_torque)
    finally:
        stop_cmd.set()
        stop_sensors.set()
        done.set()
        for t in threads:
            t.join(timeout=2.0)
        port.bus.shutdown()
