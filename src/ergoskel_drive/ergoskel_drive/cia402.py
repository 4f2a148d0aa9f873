"""The drive's side of the CiA 402 power state machine: controlword in, next state out.

canopen's ``profiles.p402`` is the master's side (the controlword to send for a
transition, the statusword masks of each state); this is what a drive does with
a controlword, as CiA 402 part 2 draws it (transitions 2-12, 15, 16), so that
the simulated drive (:mod:`.sim_drive`) answers as a real one does. Pure: no
CAN, no ROS.
"""

from __future__ import annotations

from canopen.profiles.p402 import State402

NOT_READY = 'NOT READY TO SWITCH ON'
DISABLED = 'SWITCH ON DISABLED'
READY = 'READY TO SWITCH ON'
SWITCHED_ON = 'SWITCHED ON'
ENABLED = 'OPERATION ENABLED'
QUICK_STOP = 'QUICK STOP ACTIVE'
FAULT_REACTION = 'FAULT REACTION ACTIVE'
FAULT = 'FAULT'

# Statusword bits 0-3, 5, 6 of each state (canopen's masks), with bit 4 "voltage enabled"
# where the power stage has voltage, and bit 9 "remote": the drive obeys the bus.
VOLTAGE_ENABLED = 0x0010
REMOTE = 0x0200
STATUSWORD = {state: bits for state, (_mask, bits) in State402.SW_MASK.items()}
POWERED = {READY, SWITCHED_ON, ENABLED, QUICK_STOP}

CST = 10  # modes of operation: cyclic synchronous torque

# EMCY error codes (CiA 301 and CiA 402) the simulated drive sends.
EMCY_OVER_CURRENT = 0x2310       # continuous over-current
EMCY_FOLLOWING_ERROR = 0x8611    # following error (the load does not follow the demand)
EMCY_HEARTBEAT = 0x8130          # life guard or heartbeat error: the commander went quiet
EMCY_RPDO_TIMEOUT = 0x8250       # RPDO timeout: no command within its deadline


def statusword(state: str) -> int:
    """The statusword a drive in ``state`` sends."""
    return STATUSWORD[state] | (VOLTAGE_ENABLED if state in POWERED else 0) | REMOTE


def state_of(word: int) -> str:
    """The state a statusword reports ('UNKNOWN' if none matches)."""
    for state, (mask, bits) in State402.SW_MASK.items():
        if word & mask == bits:
            return state
    return 'UNKNOWN'


def next_state(state: str, controlword: int, previous_controlword: int) -> str:
    """Where a drive in ``state`` goes on ``controlword`` (bits 0-3 and 7 decide)."""
    if state in (FAULT_REACTION, NOT_READY):
        return state  # the drive leaves these by itself, not on a command
    if state == FAULT:
        rising_reset = controlword & 0x80 and not previous_controlword & 0x80
        return DISABLED if rising_reset else FAULT  # transition 15
    if controlword & 0x80:
        return state  # fault reset outside FAULT: no transition
    voltage, quick, switch_on, enable = (controlword >> 1) & 1, (controlword >> 2) & 1, \
        controlword & 1, (controlword >> 3) & 1
    if not voltage:
        return DISABLED  # disable voltage: 7, 9, 10, 12
    if not quick:  # quick stop (active low)
        return QUICK_STOP if state in (ENABLED, QUICK_STOP) else DISABLED  # 11; 7, 10
    if state == QUICK_STOP:
        return ENABLED if switch_on and enable else QUICK_STOP  # 16
    if not switch_on:
        return READY  # shutdown: 2, 6, 8
    if state == DISABLED:
        return DISABLED  # switch on needs READY first
    if not enable:
        return SWITCHED_ON  # switch on (3) or disable operation (5)
    return ENABLED if state in (SWITCHED_ON, ENABLED) else SWITCHED_ON  # 4; 3 from READY
