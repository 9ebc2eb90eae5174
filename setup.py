"""Maps the top-level folders onto the ``pneuma`` namespace: ``robot/`` is ``pneuma.robot``, etc."""

from setuptools import find_packages, setup

ROOTS = ("robot", "sim", "server", "web")

setup(
    packages=[f"pneuma.{p}" for root in ROOTS for p in find_packages(include=[root, f"{root}.*"])],
    package_dir={f"pneuma.{root}": root for root in ROOTS},
    package_data={"pneuma.web": ["*.html", "static/*"], "pneuma.server.demos": ["sessions/*.toml"]},
)
