# ergoskel drive node parameters (ros2 launch ... drive:=canopen): the bus, the deadlines,
# and the motor the drive turns. Made by `ergoskel params --drive`; units and ranges are enforced when loaded.

drive:
  ros__parameters:
    # python-can interface: 'socketcan' on a real machine, 'virtual' for the simulated drive [read-only]
    interface: virtual
    # python-can channel: 'can0' on a real machine [read-only]
    channel: ergoskel
    # CAN bit rate (interfaces that set it; socketcan takes it from ip link) [bit/s, range [10000, 1e+06], read-only]
    bitrate_bps: 1000000
    # the drive's CANopen node-ID [range [1, 127], read-only]
    node_id: 2
    # node-ID this master sends its heartbeat as [range [1, 127], read-only]
    master_node_id: 1
    # heartbeat period of the drive and of this master [s, range [0.001, 1], read-only]
    heartbeat_period_s: 0.01
    # a heartbeat older than this is lost, on either side (drive: 0x1016) [s, range [0.002, 5], read-only]
    heartbeat_timeout_s: 0.05
    # the drive quick-stops when no command comes for this long (0x1400 sub 5); 0 = off [s, range [0, 5], read-only]
    rpdo_timeout_s: 0.05
    # the drive's answer to a SYNC must come within this; later is a SYNC overrun [s, range [0.0002, 0.5], read-only]
    sync_window_s: 0.005
    # how long configure waits for the drive to answer [s, range [0.01, 60], read-only]
    find_timeout_s: 1.0
    # run the simulated drive (ergoskel_drive.sim_drive) on the bus in this process; false on a real machine [read-only]
    simulated: true
    # armature inductance L (seed Table 1) [H, range [1e-06, 1], read-only]
    inductance_h: 0.0137
    # armature resistance R (seed Table 1) [ohm, range [0.001, 100], read-only]
    resistance_ohm: 1.28
    # torque constant Kt (seed Table 1, read as SI) [N.m/A, range [0.0001, 10], read-only]
    kt_nm_per_a: 0.1157
    # back-EMF constant Ke (seed Table 1, read as SI) [V.s/rad, range [0.0001, 10], read-only]
    ke_v_s_per_rad: 0.1157
    # rotor inertia J (seed Table 1: 13.41, read as oz.in^2) [kg.m^2, range [0, 1], read-only]
    rotor_inertia_kg_m2: 0.0002452684094622
    # viscous friction b (seed Table 1: 0.33, read as oz.in/krpm) [N.m.s/rad, range [0, 1], read-only]
    damping_nm_s_per_rad: 2.2252823215372134e-05
    # motor turns per hip turn; 60 puts the seed peak of 56 N.m at 8 A, as the seed drew [1, range [1, 500], read-only]
    gear_ratio: 60.0
    # drive supply; the terminal voltage is clipped to it [V, range [1, 400]]
    supply_voltage_v: 48.0
    # low-pass on the hip acceleration estimate used for the rotor inertia torque [s, range [0.0001, 1]]
    accel_filter_tau_s: 0.01
    # simulation step (zero-order hold) [s, range [1e-05, 0.1], read-only]
    sample_period_s: 0.001
    # deactivated, shut down or in error, the current ramps from its last command to zero over this long (0: at once); a drive then switches its power stage off [s, range [0, 1], read-only]
    stop_ramp_s: 0.05
