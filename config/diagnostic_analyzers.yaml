# diagnostic_aggregator analyzers for the rudder_fd monitor: rqt_robot_monitor then shows
#   Rudders / Fault monitor   the node's own health (inputs, rates, misbehaving drivers, latency)
#   Rudders / Fins            top, bottom, port, starboard: OK, WARN (Small fault), ERROR (blade
#                             off, jam) or STALE, each with its fault type, direction and action
# Run it beside the monitor node (the node publishes these statuses on /diagnostics while its
# parameter diagnostics_fins is true, the default):
#   ros2 run diagnostic_aggregator aggregator_node --ros-args --params-file config/diagnostic_analyzers.yaml
# A node renamed with -r __node:=NAME publishes 'NAME: ...': replace rudder_fd_monitor below.
analyzers:
  ros__parameters:
    path: AUV
    rudders:
      type: diagnostic_aggregator/AnalyzerGroup
      path: Rudders
      analyzers:
        monitor:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Fault monitor
          startswith: ['rudder_fd_monitor: Rudder fault monitor']
          remove_prefix: ['rudder_fd_monitor: ']
          num_items: 1
          timeout: 5.0
        fins:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Fins
          find_and_remove_prefix: ['rudder_fd_monitor: fin ']
          num_items: 4
          timeout: 5.0
