"""Runs one pytest file for ctest (tests/python/CMakeLists.txt): exit 77 (ctest: skipped), with the
reason, when numpy or pytest is not installed; pytest's own exit code otherwise."""

import sys

for module, package in (("numpy", "python3-numpy"), ("pytest", "python3-pytest")):
    try:
        __import__(module)
    except ImportError:
        print(f"skipped: {module} is not importable (apt-get install {package}; ./run.sh installs it)")
        sys.exit(77)

import pytest  # noqa: E402

sys.exit(pytest.main([sys.argv[1], "-q", "-rs", "-p", "no:cacheprovider"]))
