from setuptools import find_packages, setup

package_name = 'arm_mocap'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['protocols/*.yaml']},
    include_package_data=False,
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='arm suite developers',
    maintainer_email='dev@example.com',
    description='Optotrak/EMG and C3D motion-capture recordings: readers, a synthetic subject, '
                'segment reconstruction (thesis chapter 5), MCAP bags and a bag player node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'mocap_player = arm_mocap.node.mocap_player:main',
            'arm-mocap = arm_mocap.cli:main',
        ],
    },
)
