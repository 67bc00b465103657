"""Packaging of lambda_experiments (ament_python)."""

import xml.etree.ElementTree as ET
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "lambda_experiments"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", [f for f in glob("config/*") if not f.endswith(".gitkeep")]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="lambda-testbed developers",
    maintainer_email="lambda-testbed@example.org",
    description=ET.parse("package.xml").findtext("description").strip(),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder = lambda_experiments.recorder_node:main",
            "replay = lambda_experiments.replay_node:main",
            "compare = lambda_experiments.compare_cli:main",
            "bag_recover = lambda_experiments.bag_recover:main",
            "identify = lambda_experiments.identify_cli:main",
        ],
    },
)
