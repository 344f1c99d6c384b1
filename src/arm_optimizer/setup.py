from setuptools import find_packages, setup

package_name = 'arm_optimizer'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # Built-in problem definitions shipped inside the Python package.
    package_data={package_name: ['problems/*.yaml']},
    include_package_data=False,
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='arm suite developers',
    maintainer_email='dev@example.com',
    description='Optimal control of arm models by a hybrid genetic algorithm + SQP, and its action server.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'optimizer_server = arm_optimizer.node.optimizer_server:main',
            'arm-optimize = arm_optimizer.cli:main',
        ],
    },
)
