"""A simulated CiA 402 hip drive on the CAN bus: a canopen ``LocalNode`` with the package's
EDS, turning the torque it is sent into current and motion with ergoskel_motor_sim's DC motor.

What it does, as a real drive in cyclic synchronous torque (CST) does:
- SDO server on its object dictionary (``ergoskel_drive.eds``): the master maps
  the PDOs, sets the heartbeat and deadline times and the mode there;
- on each SYNC, applies the last RPDO (controlword 0x6040, mode 0x6060, target
  torque 0x6071), steps the motor one sample, and sends its three TPDOs
  (statusword, mode display, torque and current actual; position and velocity
  actual; joint torque and motor voltage);
- produces its heartbeat (0x1017), consumes the commander's (0x1016) and
  watches the RPDO deadline (0x1400 sub 5): when either runs out while it is
  powered it quick-stops, its current goes to zero at once (its current loop
  runs without SYNC), and it sends an EMCY;
- faults a real drive has, on request (:meth:`inject`).

The motion is the wearer's: the hip turns the motor through the gear whatever the
drive does, so :meth:`move` is how the world (the bag's hip angle and speed) reaches
the plant; a real drive reads it from its encoder.
"""

from __future__ import annotations

import math
import os
import threading
import time

import canopen

from ergoskel_motor_sim.dc_motor import DcMotor, MotorParams, MotorSample

from . import cia402 as S

EDS = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'ergoskel_drive.eds')
# Samples of its current loop a stopping drive runs to reach zero (3 do from 12 A at rest).
ZERO_STEPS_MAX = 100
FAULTS = ('heartbeat', 'over_current', 'following_error', 'disable', 'overrun', 'quiet')
INT16 = 32767
LIVE = ('Statusword', 'Modes of operation display', 'Torque actual value', 'Current actual value',
        'Position actual value', 'Velocity actual value', 'Joint torque actual value',
        'Motor voltage actual value')  # read from the drive as it is, not from the dictionary


def clip16(x: float) -> int:
    return max(-INT16, min(INT16, int(round(x))))


class SimulatedDrive:
    """The drive and its motor on ``network`` (a connected ``canopen.Network``)."""

    WATCH_PERIOD_S = 0.001  # how often the drive checks its deadlines (its own clock)

    def __init__(self, network: canopen.Network, node_id: int = 2,
                 motor: MotorParams | None = None) -> None:
        self.node = canopen.LocalNode(node_id, EDS)
        network.add_node(self.node)
        self.network = network
        self.motor = DcMotor(motor or MotorParams())
        self.lock = threading.Lock()
        self.state = S.DISABLED
        self.controlword = 0
        self.mode = 0
        self.mapped = False
        self.hip = (0.0, 0.0)                   # the wearer's hip: angle rad, speed rad/s
        self.demand_a = 0.0                     # current the drive is asked for, A
        # At rest and not yet stepped: its first step takes the hip's speed as it is, as the
        # motor model's does (a step here at 0 rad/s made a lift that starts moving look
        # like a jump of acceleration: seen on the public Millard stoops).
        self.out = MotorSample(current_a=0.0, voltage_v=0.0, motor_speed_rad_s=0.0,
                               joint_torque_nm=0.0)
        self.master_heartbeat = None            # monotonic time of the commander's last one
        self.last_rpdo = None                   # monotonic time of the last RPDO
        self.quiet = False                      # off the bus: answers nothing
        self.answer_delay_s = 0.0               # the next answer to SYNC this late (overrun)
        self.emcys: list[int] = []              # EMCY codes sent, in order
        self.syncs = 0
        self.node.add_write_callback(self._on_write)
        self.node.add_read_callback(self._on_read)
        network.subscribe(0x80, self._on_sync)
        self._stop = threading.Event()
        self._watch = threading.Thread(target=self._watchdog, name='sim_drive', daemon=True)
        self._watch.start()
        # Boot-up: the NMT slave goes pre-operational and says so.
        self.node.nmt.state = 'PRE-OPERATIONAL'
        network.send_message(0x700 + node_id, [0])

    # --- the world and faults ---------------------------------------------------------------

    def move(self, hip_rad: float, hip_rate_rad_s: float) -> None:
        """The wearer's hip, for the next SYNC."""
        self.hip = (hip_rad, hip_rate_rad_s)

    def inject(self, fault: str) -> None:
        """Make the drive fail as a real one can (one of :data:`FAULTS`)."""
        with self.lock:
            if fault == 'heartbeat':
                self.node.nmt.stop_heartbeat()
            elif fault == 'over_current':
                self._fault(S.EMCY_OVER_CURRENT)
            elif fault == 'following_error':
                self._fault(S.EMCY_FOLLOWING_ERROR)
            elif fault == 'disable':  # the power stage drops out (say, a safe torque off input)
                self._zero(S.DISABLED)
            elif fault == 'overrun':  # the next answer after its SYNC window (0x1007)
                window_s = self.node.sdo['Synchronous window length'].raw * 1e-6
                self.answer_delay_s = 2.0 * window_s + 0.005
            elif fault == 'quiet':
                self.quiet = True
                self.node.nmt.stop_heartbeat()
            else:
                raise ValueError(f'unknown fault {fault!r}: one of {", ".join(FAULTS)}')

    def close(self) -> None:
        self._stop.set()
        self._watch.join()
        self.node.nmt.stop_heartbeat()
        self.network.unsubscribe(0x80, self._on_sync)

    @property
    def current_a(self) -> float:
        """The armature current now, A."""
        return self.out.current_a

    # --- the bus ----------------------------------------------------------------------------

    def _on_write(self, index, subindex, od, data):
        if 0x1400 <= index < 0x1C00:
            self.mapped = False  # PDO set-up changed: read it again before the next cycle
        if index == 0x1016 and subindex == 1:
            master = (int.from_bytes(data, 'little') >> 16) & 0x7F
            self.network.subscribe(0x700 + master, self._on_master_heartbeat)

    def _on_master_heartbeat(self, can_id, data, timestamp):
        self.master_heartbeat = time.monotonic()

    def _on_rpdo(self, pdo_map):
        self.last_rpdo = time.monotonic()

    def _map(self) -> None:
        """Take the PDO map the master wrote into the dictionary (SDO) into use."""
        self.node.rpdo.read()
        self.node.tpdo.read()
        for pdo_map in self.node.rpdo.map.values():
            if pdo_map.enabled:
                pdo_map.add_callback(self._on_rpdo)
        self.mapped = True

    def _on_sync(self, can_id, data, timestamp):
        with self.lock:
            if self.quiet or self.node.nmt.state != 'OPERATIONAL':
                return
            if not self.mapped:
                self._map()
            rx = self.node.rpdo[1]
            word = rx['Controlword'].raw
            if self.state not in (S.FAULT, S.FAULT_REACTION):
                self.state = S.next_state(self.state, word, self.controlword)
            elif word & 0x80 and not self.controlword & 0x80:
                self.state = S.DISABLED
                self.node.emcy.reset()
            self.controlword = word
            torque = rx['Target torque'].raw
            rated_nm = self._stored(self.node.object_dictionary['Motor rated torque']) * 1e-3
            self.mode = rx['Modes of operation'].raw
            self.demand_a = (torque * 1e-3 * rated_nm / self.motor.params.kt_nm_per_a
                             if self.state == S.ENABLED and self.mode == S.CST else 0.0)
            self.out = self.motor.step(self.demand_a, self.hip[1])
            self.syncs += 1
            delay, self.answer_delay_s = self.answer_delay_s, 0.0  # one late answer
            if delay:
                time.sleep(delay)
            self._answer()

    def _values(self) -> dict:
        """Statusword and actual values now, by object name, in the EDS's units."""
        p, out = self.motor.params, self.out
        od = self.node.object_dictionary
        rated_nm = self._stored(od['Motor rated torque']) * 1e-3
        rated_a = self._stored(od['Motor rated current']) * 1e-3
        increments = self._stored(od['Position encoder resolution']['Encoder increments'])
        return {
            'Statusword': S.statusword(self.state),
            'Modes of operation display': self.mode,
            'Torque actual value': clip16(1e3 * p.kt_nm_per_a * out.current_a / rated_nm),
            'Current actual value': clip16(1e3 * out.current_a / rated_a),
            'Position actual value': int(round(-p.gear_ratio * self.hip[0] * increments
                                               / (2 * math.pi))),
            'Velocity actual value': int(round(1e3 * out.motor_speed_rad_s)),
            'Joint torque actual value': int(round(1e3 * out.joint_torque_nm)),
            'Motor voltage actual value': int(round(1e3 * out.voltage_v)),
        }

    def _stored(self, obj) -> int:
        return obj.decode_raw(self.node.get_data(obj.index, obj.subindex))

    def _on_read(self, index, subindex, od):
        if od.name in LIVE:
            return self._values()[od.name]
        return None

    def _answer(self) -> None:
        values = self._values()
        for pdo_map in self.node.tpdo.map.values():
            if not pdo_map.enabled:
                continue
            for var in pdo_map:
                var.raw = values[var.name]
            pdo_map.transmit()

    # --- the drive's own clock ------------------------------------------------------------

    def _watchdog(self) -> None:
        """Quick-stop when the commander's heartbeat or the RPDO deadline runs out."""
        while not self._stop.wait(self.WATCH_PERIOD_S):
            with self.lock:
                if self.quiet or self.state not in (S.ENABLED, ):
                    continue
                now = time.monotonic()
                od = self.node.sdo
                heartbeat_s = (od[0x1016][1].raw & 0xFFFF) * 1e-3
                deadline_s = od[0x1400][5].raw * 1e-3
                if heartbeat_s and (self.master_heartbeat is None
                                    or now - self.master_heartbeat > heartbeat_s):
                    self._quick_stop(S.EMCY_HEARTBEAT)
                elif deadline_s and self.last_rpdo is not None \
                        and now - self.last_rpdo > deadline_s:
                    self._quick_stop(S.EMCY_RPDO_TIMEOUT)

    def _quick_stop(self, code: int) -> None:
        """Quick stop, option code 2: current to zero, then switch on disabled."""
        self._zero(S.QUICK_STOP)
        self._emcy(code)
        self.state = S.DISABLED

    def _fault(self, code: int) -> None:
        self._zero(S.FAULT)
        self._emcy(code)

    def _zero(self, state: str) -> None:
        """The power stage stops driving current: its current loop runs on to zero by
        itself, SYNC or not (from 4 A one sample leaves 0.3 A: the supply bounds di/dt)."""
        self.state = state
        self.demand_a = 0.0
        for _ in range(ZERO_STEPS_MAX):
            if abs(self.out.current_a) < 1e-9:
                break
            self.out = self.motor.step(0.0, self.hip[1])

    def _emcy(self, code: int) -> None:
        self.emcys.append(code)
        self.node.sdo['Error code'].raw = code
        self.node.emcy.send(code, register=0x01)
