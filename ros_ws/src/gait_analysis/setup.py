"""ament_python package definition for gait_analysis."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'gait_analysis'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['data/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/launch', glob('launch/*.py')),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='ToeTune developers',
    maintainer_email='dev@toetune.invalid',
    description='Gait events, spatiotemporal analysis and preference statistics.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'analysis = gait_analysis.analysis_node:main',
            'experiment_report = gait_analysis.experiment_report:main',
            'stride_report = gait_analysis.stride_report:main',
            'gait_events = gait_analysis.gait_events_node:main',
            'detect_events = gait_analysis.detect_cli:main',
            'import_trc = gait_analysis.import_cli:main_trc',
            'import_c3d = gait_analysis.import_cli:main_c3d',
            'synth_bag = gait_analysis.synth_cli:main',
            'replay = gait_analysis.replay:main',
            'report = gait_analysis.html_report:main',
        ],
    },
)
