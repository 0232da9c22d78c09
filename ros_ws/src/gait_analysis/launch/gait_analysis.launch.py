"""Gait events and analysis: ``ros2 launch gait_analysis gait_analysis.launch.py
[params:=FILE] [bag:=PATH]`` (live when bag is empty)."""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default = os.path.join(get_package_share_directory('gait_analysis'), 'config',
                           'gait_analysis.yaml')
    params = LaunchConfiguration('params')
    return LaunchDescription([
        DeclareLaunchArgument('params', default_value=default),
        DeclareLaunchArgument('bag', default_value=''),
        Node(package='gait_analysis', executable='gait_events', name='gait_events',
             parameters=[params, {'bag': LaunchConfiguration('bag')}], output='screen'),
        Node(package='gait_analysis', executable='analysis', name='gait_analysis',
             parameters=[params], output='screen'),
    ])
