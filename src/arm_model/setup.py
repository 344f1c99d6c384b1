from setuptools import find_packages, setup

package_name = 'arm_model'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # Model definitions shipped inside the Python package (arm_model/models/).
    package_data={package_name: ['models/*.graph', 'models/*.yaml', 'models/*.osim']},
    include_package_data=False,
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='arm suite developers',
    maintainer_email='dev@example.com',
    description='Arm models, equations of motion, optimal-control prediction and the ROS 2 model server.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'model_server = arm_model.node.model_server:main',
            'arm-model = arm_model.cli:main',
        ],
    },
)
