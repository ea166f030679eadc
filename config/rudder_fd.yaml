# Parameters of the rudder_fd monitor node (rudder-fd monitor / ros2 run rudder_fd monitor).
# Defaults shown; every value is checked at start-up (type, range, choices) and a bad one
# stops the node with one line. Generated from rudder_fd/params.py; a test keeps them equal.
#   rudder-fd monitor --params-file config/rudder_fd.yaml
#   ros2 run rudder_fd monitor --ros-args --params-file config/rudder_fd.yaml
# /**/rudder_fd_monitor: this node in any namespace (a bare "rudder_fd_monitor:" reaches it only
# in the root namespace: rcl would ignore it under -r __ns:=/auv1 or a launch namespace).
/**/rudder_fd_monitor:
  ros__parameters:
    # TorchScript model from 'rudder-fd train'; empty: the shipped sailfish210 model (share/rudder_fd/models)
    model: ""
    # hardware_id of the published diagnostic statuses (settable at run time)
    hardware_id: "auv"
    # deflection rule: 'cusum' (ours) or 'persistence' (the paper's 5 s window) (one of: cusum, persistence)
    detector: "cusum"
    # with 'cusum', also alarm on a weak, lasting roll residual (its 20 s mean beyond the model's calibrated level): a small fin offset that a roll-holding autopilot mostly cancels; a model trained without the level (older) runs the CUSUM alone
    shift_detector: true
    # frames of the AHRS and DVL messages: 'auto' (REP-103 unless the frame id ends in _ned / _frd), 'rep103' or 'ned' (one of: auto, rep103, ned)
    frame: "auto"
    # AHRS input (sensor_msgs/msg/Imu); relative names resolve in the node's namespace
    ahrs_topic: "ahrs/imu"
    # DVL input: body velocity over ground
    dvl_topic: "dvl/twist"
    # message type of dvl_topic (one of: geometry_msgs/msg/TwistWithCovarianceStamped, geometry_msgs/msg/TwistStamped, nav_msgs/msg/Odometry)
    dvl_type: "geometry_msgs/msg/TwistWithCovarianceStamped"
    # propeller shaft speed input (rad/s)
    propeller_topic: "thruster/state"
    # message type of propeller_topic (one of: sensor_msgs/msg/JointState, std_msgs/msg/Float64MultiArray)
    propeller_type: "sensor_msgs/msg/JointState"
    # joint name of the propeller in a JointState
    propeller_joint: "propeller"
    # fin angle commands input (rad)
    command_topic: "rudder/command"
    # message type of command_topic (one of: sensor_msgs/msg/JointState, std_msgs/msg/Float64MultiArray)
    command_type: "sensor_msgs/msg/JointState"
    # fin servo currents input (A); "" if the vehicle has no fin current sensors (jam and blade off from the currents are then off)
    current_topic: "rudder/current"
    # message type of current_topic (one of: sensor_msgs/msg/JointState, std_msgs/msg/Float64MultiArray)
    current_type: "sensor_msgs/msg/JointState"
    # JointState joint names of the top, bottom, port and starboard fins
    fin_joints: ["fin_top", "fin_bottom", "fin_port", "fin_starboard"]
    # fin of each element of a Float64MultiArray (Stonefish style) (one of: top, bottom, port, starboard)
    fin_order: ["top", "bottom", "port", "starboard"]
    # per fin (top, bottom, port, starboard): -1 where the vehicle's command sign is opposite to rudder_fd's (vertical + = trailing edge to starboard, horizontal + = up) (one of: 1, -1)
    fin_signs: [1.0, 1.0, 1.0, 1.0]
    # ahrs is stale when its newest stamp is older than this (s, sample time) (range [0.05, 600])
    timeout_ahrs_s: 0.5
    # dvl is stale when its newest stamp is older than this (s, sample time) (range [0.05, 600])
    timeout_dvl_s: 5.0
    # propeller is stale when its newest stamp is older than this (s, sample time) (range [0.05, 600])
    timeout_propeller_s: 1.0
    # command is stale when its newest stamp is older than this (s, sample time) (range [0.05, 600])
    timeout_command_s: 1.0
    # current is stale when its newest stamp is older than this (s, sample time) (range [0.05, 600])
    timeout_current_s: 1.0
    # no input at all for this long (s, wall clock): STALE even if the clock stopped (a paused bag) (range [0.1, 600]; settable at run time)
    silence_timeout_s: 2.0
    # rate of /diagnostics and of the /rudder_fault heartbeat (Hz, wall clock); /rudder_fault is also published at once on every change (range [0.1, 50]; settable at run time)
    publish_rate_hz: 1.0
    # publish ~/residual, ~/threshold and ~/prediction every monitor tick (settable at run time)
    publish_signals: true
    # also put one status per fin ('<node name>: fin top', ...) in /diagnostics, for diagnostic_aggregator and rqt_robot_monitor (config/diagnostic_analyzers.yaml) (settable at run time)
    diagnostics_fins: true
    # hold samples up to this long (s, sample time) to feed them in stamp order, as a bag is read offline; 0 = at once (least latency). Set about 1 when replaying faster than real time, so a topic the scheduler delays does not look stale (range [0, 10])
    reorder_window_s: 0.0
    # subscription history depth of the inputs (sensor-data QoS, best effort); 1000 holds 1 s of a 50 Hz AHRS replayed at 20x while the node is busy (range [1, 100000])
    qos_depth: 1000
    # a latched fault clears after this long without evidence (s) (range [1, 86400])
    clear_s: 30.0
    # stall current held this long is a jam (s) (range [0.1, 30])
    jam_hold_s: 1.0
    # near-zero load current held this long is a lost blade (s) (range [0.1, 30])
    blade_off_hold_s: 1.5
    # residual window that decides the fin and direction (s) (range [0.2, 30])
    isolation_window_s: 1.5
