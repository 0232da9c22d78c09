"""The tuning loop on a real ROS 2 install: gait events -> optimizer setpoints -> analysis.

``ros2 launch toe_opt tuning.launch.py [params:=FILE]``; parameters of all three nodes come
from one YAML (default: toe_opt's config/tuning.yaml). ``scripts/run_pipeline`` starts the
same executables with the same YAML where ``ros2 launch`` is not installed.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default = os.path.join(get_package_share_directory('toe_opt'), 'config', 'tuning.yaml')
    params = LaunchConfiguration('params')
    return LaunchDescription([
        DeclareLaunchArgument('params', default_value=default),
        Node(package='gait_analysis', executable='gait_events', name='gait_events',
             parameters=[params], output='screen'),
        Node(package='toe_opt', executable='optimizer', name='toe_optimizer',
             parameters=[params], output='screen'),
        Node(package='gait_analysis', executable='analysis', name='gait_analysis',
             parameters=[params], output='screen'),
    ])
