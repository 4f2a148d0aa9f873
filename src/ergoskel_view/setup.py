from setuptools import find_packages, setup

package_name = 'ergoskel_view'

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
    extras_require={'test': ['pytest', 'urdfdom-py']},
    zip_safe=True,
    maintainer='ergoskel developers',
    maintainer_email='dev@ergoskel.org',
    description='View stage of ergoskel: the wearer\'s URDF, /tf and markers for RViz and '
                'Foxglove.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'view = ergoskel_view.view_node:main',
        ],
    },
)
