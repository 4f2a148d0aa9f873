from setuptools import find_packages, setup

package_name = 'ergoskel_estimation'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': '.'},  # flat layout, declared: pip -e puts this folder on sys.path
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy'],
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='ergoskel developers',
    maintainer_email='dev@ergoskel.org',
    description='Estimation stage of ergoskel: marker kinematics, HD regression, required hip torque and back compressive force.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hd = ergoskel_estimation.hd_node:main',
            'required_torque = ergoskel_estimation.required_torque_node:main',
        ],
    },
)
