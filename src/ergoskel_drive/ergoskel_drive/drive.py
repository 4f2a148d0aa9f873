"""The CANopen master of the hip drive: CiA 402 in cyclic synchronous torque, one SYNC a sample.

Built on the ``canopen`` library (SDO, PDO, NMT, EMCY, SYNC) over ``python-can``;
no CAN framing or SDO protocol is written here. A :class:`Drive`:

- :meth:`configure`: connects to the bus, finds the drive (its device type says
  CiA 402, its supported modes include CST), reads its rated torque and current,
  maps the PDOs (RPDO 1: controlword, mode, target torque; TPDO 1-3: statusword,
  mode display, torque and current actual; position and velocity actual; joint
  torque and motor voltage; all synchronous), sets the heartbeat times both ways
  and the RPDO deadline, starts the drive (NMT operational) and its own heartbeat;
- :meth:`enable`: walks the power state machine to OPERATION ENABLED, one SYNC a step;
- :meth:`cycle`: one sample: target torque out, SYNC, the answer in;
- :meth:`disable`: zero torque, then shutdown (the power stage off);
- :meth:`close`: the drive back to pre-operational, off the bus.

Any fault (:data:`FAULT_KINDS`) is kept as a :class:`DriveFault` with its reason
(:attr:`Drive.fault`, the first since :meth:`enable`), and from then on the drive is
sent quick stop and zero torque until it is enabled again.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from typing import NamedTuple

import can
import canopen
from canopen.profiles.p402 import State402

from ergoskel_common.params import param
from ergoskel_motor_sim.dc_motor import MotorParams

from . import cia402 as S
from .sim_drive import EDS, clip16

FAULT_KINDS = ('heartbeat', 'emcy', 'left_enabled', 'sync_overrun', 'bus_quiet', 'bus_error',
               'not_found')
DEVICE_TYPE_402 = 0x0192  # 0x1000 low word: the CiA 402 profile
CST_SUPPORTED = 0x0200    # 0x6502 bit 9
EMCY_TEXT = {S.EMCY_OVER_CURRENT: 'over-current', S.EMCY_FOLLOWING_ERROR: 'following error',
             S.EMCY_HEARTBEAT: 'the drive lost the commander heartbeat',
             S.EMCY_RPDO_TIMEOUT: 'the drive saw no command within its RPDO deadline'}


@dataclasses.dataclass(frozen=True)
class DriveParams:
    """The bus and the drive (ROS node name ``drive``)."""

    interface: str = param('virtual', unit='', read_only=True,
                           doc="python-can interface: 'socketcan' on a real machine, 'virtual' "
                               'for the simulated drive')
    channel: str = param('ergoskel', unit='', read_only=True,
                         doc="python-can channel: 'can0' on a real machine")
    bitrate_bps: int = param(1000000, unit='bit/s', low=10000, high=1000000, read_only=True,
                             doc='CAN bit rate (interfaces that set it; socketcan takes it '
                                 'from ip link)')
    node_id: int = param(2, unit='', low=1, high=127, read_only=True,
                         doc="the drive's CANopen node-ID")
    master_node_id: int = param(1, unit='', low=1, high=127, read_only=True,
                                doc='node-ID this master sends its heartbeat as')
    heartbeat_period_s: float = param(
        0.01, unit='s', low=0.001, high=1.0, read_only=True,
        doc='heartbeat period of the drive and of this master')
    heartbeat_timeout_s: float = param(
        0.05, unit='s', low=0.002, high=5.0, read_only=True,
        doc='a heartbeat older than this is lost, on either side (drive: 0x1016)')
    rpdo_timeout_s: float = param(
        0.05, unit='s', low=0.0, high=5.0, read_only=True,
        doc="the drive quick-stops when no command comes for this long (0x1400 sub 5); 0 = off")
    sync_window_s: float = param(
        0.005, unit='s', low=0.0002, high=0.5, read_only=True,
        doc="the drive's answer to a SYNC must come within this; later is a SYNC overrun")
    find_timeout_s: float = param(1.0, unit='s', low=0.01, high=60.0, read_only=True,
                                  doc='how long configure waits for the drive to answer')
    simulated: bool = param(True, unit='', read_only=True,
                            doc='run the simulated drive (ergoskel_drive.sim_drive) on the bus '
                                'in this process; false on a real machine')

    def check(self) -> str | None:
        if self.heartbeat_timeout_s <= self.heartbeat_period_s:
            return (f'heartbeat_timeout_s ({self.heartbeat_timeout_s} s) must exceed '
                    f'heartbeat_period_s ({self.heartbeat_period_s} s)')
        if self.master_node_id == self.node_id:
            return f'master_node_id and node_id are both {self.node_id}'
        return None


class DriveFault(RuntimeError):
    """The drive cannot be trusted to follow the command: torque is zero from now on."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind


class Answer(NamedTuple):
    """What the drive measured at one SYNC (SI, at the hip unless said)."""

    joint_torque_nm: float
    current_a: float
    voltage_v: float
    motor_speed_rad_s: float
    hip_rad: float
    hip_rate_rad_s: float
    statusword: int


class Drive:
    """One CiA 402 drive on one bus (see the module docstring)."""

    def __init__(self, params: DriveParams, motor: MotorParams | None = None,
                 network: canopen.Network | None = None) -> None:
        """``motor``: the motor the drive runs; its torque constant turns the commanded
        current into target torque, its gear ratio the encoder into the hip angle."""
        self.params = params
        self.motor = motor or MotorParams()
        self.network = network or canopen.Network()
        self._own_network = network is None
        self.node = None
        self.rated_torque_nm = math.nan
        self.rated_current_a = math.nan
        self.increments = 0
        self.fault: DriveFault | None = None   # the first fault since enable: it decides
        self.faults: list[DriveFault] = []      # every fault seen, in order
        self._answered = threading.Event()
        self._silent = False  # faulted and not answering: send, but do not wait
        self._heartbeat_at = None   # monotonic time of the drive's last heartbeat
        self._heard_at = None       # ... of any frame from the drive
        self._heartbeat_task = None
        self._enabled = False
        self._running = False  # configured: PDOs mapped, NMT operational

    # --- lifecycle ------------------------------------------------------------------------

    def configure(self) -> None:
        p = self.params
        if self._own_network:
            self.network.connect(interface=p.interface, channel=p.channel, bitrate=p.bitrate_bps)
        node = self.node = self.network.add_node(p.node_id, EDS)
        node.nmt.add_heartbeat_callback(self._on_heartbeat)
        node.emcy.add_callback(self._on_emcy)
        try:
            # The first answer may take a drive still booting; the rest come at once.
            quick, node.sdo.RESPONSE_TIMEOUT = node.sdo.RESPONSE_TIMEOUT, p.find_timeout_s
            try:
                device_type = node.sdo[0x1000].raw
            finally:
                node.sdo.RESPONSE_TIMEOUT = quick
            if device_type & 0xFFFF != DEVICE_TYPE_402:
                raise DriveFault('not_found', f'node {p.node_id} is not a CiA 402 drive '
                                              f'(device type 0x{device_type:08X})')
            if not node.sdo[0x6502].raw & CST_SUPPORTED:
                raise DriveFault('not_found', f'node {p.node_id} has no cyclic synchronous '
                                              'torque mode (0x6502 bit 9)')
            self.rated_torque_nm = node.sdo['Motor rated torque'].raw * 1e-3
            self.rated_current_a = node.sdo['Motor rated current'].raw * 1e-3
            self.increments = node.sdo['Position encoder resolution']['Encoder increments'].raw
            node.nmt.state = 'PRE-OPERATIONAL'
            self._map_pdos()
            node.sdo['Modes of operation'].raw = S.CST
            # The SYNC period and window, for a drive that times its cycle by them.
            node.sdo['Communication cycle period'].raw = _us(self.motor.sample_period_s)
            node.sdo['Synchronous window length'].raw = _us(p.sync_window_s)
            node.sdo['Producer heartbeat time'].raw = _ms(p.heartbeat_period_s)
            node.sdo[0x1016][1].raw = (p.master_node_id << 16) | _ms(p.heartbeat_timeout_s)
            node.sdo[0x1400][5].raw = _ms(p.rpdo_timeout_s)
        except canopen.SdoCommunicationError as e:
            raise DriveFault('not_found', f'no answer from drive node {p.node_id} on '
                                          f'{p.interface}:{p.channel} ({e})') from None
        self._heartbeat_task = self.network.send_periodic(
            0x700 + p.master_node_id, [0x05], p.heartbeat_period_s)
        node.nmt.state = 'OPERATIONAL'
        for tpdo in node.tpdo.map.values():
            if tpdo.enabled:
                tpdo.add_callback(self._on_tpdo)
        self._last_tpdo = max(n for n, m in node.tpdo.map.items() if m.enabled)
        self._running = True

    def enable(self) -> None:
        """Walk the state machine to OPERATION ENABLED (fault reset first if faulted);
        raises :class:`DriveFault`, kept in :attr:`fault` too, if it cannot."""
        self.fault, self._silent = None, False
        target = S.ENABLED
        for _ in range(8):  # at most: fault reset, shutdown, switch on, enable, and retries
            state = self._state()
            if state == target:
                self._enabled = True
                return
            if state == S.FAULT:
                word = State402.CW_SWITCH_ON_DISABLED  # fault reset (rising edge of bit 7)
            else:
                word = State402.TRANSITIONTABLE.get(
                    (state, target), State402.TRANSITIONTABLE.get(
                        (state, State402.next_state_indirect(state)), State402.CW_SHUTDOWN))
            self._exchange(word, 0)
        self._trip('left_enabled', f'drive node {self.params.node_id} did not reach OPERATION '
                                   f'ENABLED (it is {self._state()})')
        raise self.fault

    def disable(self) -> None:
        """Zero torque for one cycle, then shutdown: the power stage stops driving current."""
        self._enabled = False
        if not self._running:
            return  # never configured: its power stage was never on
        try:
            self._exchange(State402.CW_OPERATION_ENABLED, 0)
            self._exchange(State402.CW_SHUTDOWN, 0)
        except DriveFault:
            pass  # a drive that does not answer is stopped by its own deadlines

    def close(self) -> None:
        self._running = False
        if self._heartbeat_task is not None:
            self._heartbeat_task.stop()
            self._heartbeat_task = None
        if self.node is not None:
            try:
                self.node.nmt.state = 'PRE-OPERATIONAL'
            except (canopen.nmt.NmtError, can.CanError):
                pass  # a bus already gone: the drive's own deadlines stop it
        if self._own_network:
            self.network.disconnect()

    def stop_heartbeat(self) -> None:
        """This master stops its heartbeat, as it does when its process dies."""
        if self._heartbeat_task is not None:
            self._heartbeat_task.stop()
            self._heartbeat_task = None

    # --- one sample -----------------------------------------------------------------------

    def cycle(self, current_a: float) -> Answer | None:
        """Command ``current_a`` (A, at the motor) for one sample; the drive's answer, or None
        if it gave none.

        Faulted (:attr:`fault`), the drive is sent quick stop and zero torque; disabled,
        shutdown and zero. A fault found in this cycle sends quick stop at once.
        """
        if self.fault is not None:
            word, current_a = State402.CW_QUICK_STOP, 0.0
        elif not self._enabled:
            word, current_a = State402.CW_SHUTDOWN, 0.0
        else:
            word = State402.CW_OPERATION_ENABLED
        was = self.fault
        answer = None
        if self.fault is not None and self._silent:
            # A faulted drive that has missed an answer: waiting out the SYNC window every
            # sample would stall the loop for nothing, so until it is enabled again its
            # answer is the one that came since the last SYNC, if any (a sample late).
            answered = self._answered.is_set()
            try:
                self._send(word, 0)
            except DriveFault:
                return None
            if answered:
                return self._answer()
            heard = self._heard_at
            if heard is None or time.monotonic() - heard > self.params.heartbeat_timeout_s:
                self._missed(time.monotonic())  # now the bus has been quiet for long enough
            return None
        try:
            answer = self._exchange(word, self._torque_permille(current_a))
            self._check_heartbeat()
            state = S.state_of(answer.statusword)
            if self._enabled and state != S.ENABLED:
                self._trip('left_enabled', f'the drive left OPERATION ENABLED: it is {state}')
        except DriveFault:
            pass  # kept in self.fault
        if self.fault is not None and was is None:
            self._stop_now()
        return answer

    def _stop_now(self) -> None:
        """Quick stop and zero torque, without waiting for an answer."""
        try:
            self._send(State402.CW_QUICK_STOP, 0)
        except DriveFault:
            pass  # a bus that cannot send: the drive's own deadlines stop it

    def _torque_permille(self, current_a: float) -> int:
        if not math.isfinite(current_a):
            return 0
        return clip16(1e3 * self.motor.kt_nm_per_a * current_a / self.rated_torque_nm)

    def _send(self, controlword: int, torque_permille: int) -> None:
        """RPDO out, then SYNC: the drive applies the RPDO at the SYNC."""
        rx = self.node.rpdo[1]
        rx['Controlword'].raw = controlword
        rx['Modes of operation'].raw = S.CST
        rx['Target torque'].raw = torque_permille
        self._answered.clear()
        try:
            rx.transmit()
            self.network.sync.transmit()
        except Exception as e:  # python-can's CanError and OS errors of a real interface
            self._trip('bus_error', f'cannot send on {self.params.interface}:'
                                    f'{self.params.channel}: {e}')
            self._silent = True
            raise self.fault from None

    def _exchange(self, controlword: int, torque_permille: int) -> Answer:
        """RPDO out, SYNC, wait for the last TPDO of the answer."""
        sent = time.monotonic()
        self._send(controlword, torque_permille)
        if not self._answered.wait(self.params.sync_window_s):
            self._missed(sent)
            self._silent = True
            raise self.fault
        return self._answer()

    def _missed(self, sent: float) -> None:
        p = self.params
        heard = self._heartbeat_at
        window_ms = 1e3 * p.sync_window_s
        if heard is None or sent - heard > p.heartbeat_timeout_s:
            silent = 'ever' if self._heard_at is None else \
                f'{1e3 * (time.monotonic() - self._heard_at):.0f} ms'
            self._trip('bus_quiet', f'bus quiet: no answer to SYNC and no heartbeat from '
                                    f'drive node {p.node_id} (nothing heard for {silent})')
        else:
            self._trip('sync_overrun', f'SYNC overrun: drive node {p.node_id} did not answer '
                                       f'within {window_ms:g} ms')

    def _answer(self) -> Answer:
        tx = self.node.tpdo
        n = self.motor.gear_ratio
        hip = -tx[2]['Position actual value'].raw * 2 * math.pi / (self.increments * n)
        speed = tx[2]['Velocity actual value'].raw * 1e-3
        return Answer(joint_torque_nm=tx[3]['Joint torque actual value'].raw * 1e-3,
                      current_a=tx[1]['Current actual value'].raw * 1e-3 * self.rated_current_a,
                      voltage_v=tx[3]['Motor voltage actual value'].raw * 1e-3,
                      motor_speed_rad_s=speed, hip_rad=hip, hip_rate_rad_s=-speed / n,
                      statusword=tx[1]['Statusword'].raw)

    def _state(self) -> str:
        try:
            return S.state_of(self.node.sdo['Statusword'].raw)
        except canopen.SdoCommunicationError as e:
            self._trip('bus_quiet', f'drive node {self.params.node_id} does not answer ({e})')
            raise self.fault from None

    # --- what the drive says by itself ------------------------------------------------------

    def _check_heartbeat(self) -> None:
        p = self.params
        at = self._heartbeat_at
        if at is None or time.monotonic() - at > p.heartbeat_timeout_s:
            self._trip('heartbeat', f'lost heartbeat from drive node {p.node_id} (none for '
                                    f'{1e3 * p.heartbeat_timeout_s:g} ms)')

    def _trip(self, kind: str, reason: str) -> None:
        if not any(f.kind == kind for f in self.faults[-1:]):
            self.faults.append(DriveFault(kind, reason))
        if self.fault is None:
            self.fault = self.faults[-1]
        self._enabled = False

    def _on_heartbeat(self, state: int) -> None:
        self._heartbeat_at = self._heard_at = time.monotonic()

    def _on_emcy(self, error) -> None:
        self._heard_at = time.monotonic()
        if error.code == 0:
            return  # error reset
        text = EMCY_TEXT.get(error.code, error.get_desc() or 'unknown')
        self._trip('emcy', f'EMCY 0x{error.code:04X} from drive node {self.params.node_id}: '
                           f'{text}')

    def _on_tpdo(self, pdo_map) -> None:
        self._heard_at = time.monotonic()
        if pdo_map.map_array.od.index - 0x1A00 + 1 == self._last_tpdo:
            self._answered.set()

    # --- set-up -----------------------------------------------------------------------------

    def _map_pdos(self) -> None:
        node = self.node
        node.rpdo.read()
        node.tpdo.read()
        plan = {('rpdo', 1): ('Controlword', 'Modes of operation', 'Target torque'),
                ('tpdo', 1): ('Statusword', 'Modes of operation display', 'Torque actual value',
                              'Current actual value'),
                ('tpdo', 2): ('Position actual value', 'Velocity actual value'),
                ('tpdo', 3): ('Joint torque actual value', 'Motor voltage actual value')}
        for (kind, number), names in plan.items():
            pdo_map = getattr(node, kind)[number]
            pdo_map.clear()
            for name in names:
                pdo_map.add_variable(name)
            pdo_map.trans_type = 1  # synchronous: applied (RPDO) or sent (TPDO) on every SYNC
            pdo_map.enabled = True
            pdo_map.save()


def _us(seconds: float) -> int:
    return int(round(seconds * 1e6))


def _ms(seconds: float) -> int:
    return max(1, int(round(seconds * 1e3))) if seconds > 0 else 0
