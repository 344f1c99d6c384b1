from setuptools import find_packages, setup

package_name = 'arm_compare'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='arm suite developers',
    maintainer_email='dev@example.com',
    description='Comparison of predicted arm motion with observed trials: kinematics, '
                'counter-movement, controls against EMG, figures, report, ROS 2 node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'compare_node = arm_compare.node.compare_node:main',
            'arm-compare = arm_compare.cli:main',
            'arm-suite = arm_compare.main_job:main',
            'arm-identify = arm_compare.identify_cli:main',
            'identify_server = arm_compare.node.identify_server:main',
        ],
    },
)
