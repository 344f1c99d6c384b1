from setuptools import find_packages, setup

package_name = 'arm_records'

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
    description='The suite\'s record formats: topic names and message types, the rosbags '
                'type store, stamps, array layouts (no ROS imports).',
    license='Apache-2.0',
    tests_require=['pytest'],
)
