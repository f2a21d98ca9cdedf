"""gpr-loc HVS-Net saliency gate: is a B-scan pair good enough for GPR odometry?"""

from glob import glob

from setuptools import find_packages, setup

package_name = "gpr_saliency"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["weights/*.pt", "weights/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="gpr-loc developers",
    maintainer_email="dev@gpr-loc.invalid",
    description="gpr-loc HVS-Net saliency gate: is a B-scan pair good enough for GPR odometry?",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "gpr_saliency_node=gpr_saliency.ros.node:main",
        ],
    },
)
