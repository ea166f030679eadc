"""Launch the rudder_fd monitor node with its parameter file (for a ROS 2 Jazzy install).

    ros2 launch rudder_fd rudder_fd.launch.py
    ros2 launch rudder_fd rudder_fd.launch.py use_sim_time:=true namespace:=auv1
    ros2 launch rudder_fd rudder_fd.launch.py params_file:=/path/to/my_auv.yaml

The package itself never imports launch; this file is installed to share/rudder_fd/launch.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    config = os.path.join(get_package_share_directory('rudder_fd'), 'config', 'rudder_fd.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=config,
                              description='parameter file of the monitor (see config/rudder_fd.yaml)'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow /clock, e.g. of a replayed bag'),
        DeclareLaunchArgument('namespace', default_value='', description='namespace of the node'),
        Node(
            package='rudder_fd',
            executable='monitor',
            name='rudder_fd_monitor',
            namespace=LaunchConfiguration('namespace'),
            parameters=[LaunchConfiguration('params_file'),
                        {'use_sim_time': LaunchConfiguration('use_sim_time')}],
            output='screen',
            emulate_tty=True,
        ),
    ])
