"""Package layout: the design card's top-level folders live inside one namespace.

``tasks/`` installs as ``interaction_bench.tasks``, ``controllers/`` as
``interaction_bench.controllers`` and ``models/`` (MJCF data) as
``interaction_bench.models``, so no top-level ``tasks`` or ``controllers``
package is ever put into site-packages. Everything else is in pyproject.toml.
"""

from setuptools import find_packages, setup

MAPPED_FOLDERS = {
    "interaction_bench.tasks": "tasks",
    "interaction_bench.controllers": "controllers",
    "interaction_bench.models": "models",
}


def _packages() -> list[str]:
    packages = find_packages(include=["interaction_bench", "interaction_bench.*"])
    for namespace, folder in MAPPED_FOLDERS.items():
        packages.append(namespace)
        packages += [f"{namespace}.{name}" for name in find_packages(folder)]
    return packages


setup(
    packages=_packages(),
    package_dir={"interaction_bench": "interaction_bench", **MAPPED_FOLDERS},
)
