# Wheels for every platform a lab runs, the sdist, and a PyPI release on a version tag.
#
# One abi3 wheel (cp39-abi3) per platform serves CPython 3.9 and later. Every wheel is installed
# into a fresh environment without Rust and the test suite runs against it (aarch64 Linux under
# emulation; the source tree has no importable dmpkit, so the tests import the wheel). A tag v*
# publishes to PyPI through trusted publishing (no token stored). .ci/run lints this file (the
# workflow schema and zizmor); it runs on GitHub, not on the project's own build machine.
name: release

on:
  push:
    branches: [main]
    tags: ["v*"]
  pull_request:
  workflow_dispatch:

permissions:
  contents: read

concurrency:
  group: release-${{ github.ref }}
  cancel-in-progress: true

jobs:
  linux:
    name: linux ${{ matrix.target }}
    runs-on: ubuntu-22.04
    strategy:
      fail-fast: false
      matrix:
        target: [x86_64, aarch64]
    steps:
      - uses: actions/checkout@v5
        with:
          persist-credentials: false
      - uses: actions/setup-python@v6
        with:
          python-version: "3.11"
      - name: build the manylinux2014 wheel
        uses: PyO3/maturin-action@v1
        with:
          target: ${{ matrix.target }}
          manylinux: "2014"
          args: --release --strip --out dist
      - name: test the wheel (x86_64)
        if: matrix.target == 'x86_64'
        run: |
          python -m venv /tmp/venv
          /tmp/venv/bin/pip install "dmpkit[test]" --find-links dist --only-binary dmpkit
          /tmp/venv/bin/python -m pytest -q
      - name: test the wheel (aarch64, emulated)
        if: matrix.target == 'aarch64'
        uses: uraimo/run-on-arch-action@v3
        with:
          arch: aarch64
          distro: ubuntu22.04
          githubToken: ${{ github.token }}
          install: |
            apt-get update
            apt-get install -y --no-install-recommends python3 python3-venv python3-pip
          run: |
            python3 -m venv /tmp/venv
            /tmp/venv/bin/pip install "dmpkit[test]" --find-links dist --only-binary dmpkit
            /tmp/venv/bin/python -m pytest -q -x
      - uses: actions/upload-artifact@v4
        with:
          name: wheels-linux-${{ matrix.target }}
          path: dist

  macos:
    name: macos ${{ matrix.target }}
    runs-on: ${{ matrix.runner }}
    strategy:
      fail-fast: false
      matrix:
        include:
          - runner: macos-13
            target: x86_64
          - runner: macos-14
            target: aarch64
    steps:
      - uses: actions/checkout@v5
        with:
          persist-credentials: false
      - uses: actions/setup-python@v6
        with:
          python-version: "3.11"
      - name: build the wheel
        uses: PyO3/maturin-action@v1
        with:
          target: ${{ matrix.target }}
          args: --release --strip --out dist
      - name: test the wheel
        run: |
          python -m venv /tmp/venv
          /tmp/venv/bin/pip install "dmpkit[test]" --find-links dist --only-binary dmpkit
          /tmp/venv/bin/python -m pytest -q
      - uses: actions/upload-artifact@v4
        with:
          name: wheels-macos-${{ matrix.target }}
          path: dist

  windows:
    name: windows x64
    runs-on: windows-latest
    steps:
      - uses: actions/checkout@v5
        with:
          persist-credentials: false
      - uses: actions/setup-python@v6
        with:
          python-version: "3.11"
          architecture: x64
      - name: build the wheel
        uses: PyO3/maturin-action@v1
        with:
          target: x64
          args: --release --out dist
      - name: test the wheel
        shell: bash
        run: |
          python -m venv venv
          venv/Scripts/pip install "dmpkit[test]" --find-links dist --only-binary dmpkit
          venv/Scripts/python -m pytest -q
      - uses: actions/upload-artifact@v4
        with:
          name: wheels-windows-x64
          path: dist

  sdist:
    runs-on: ubuntu-22.04
    steps:
      - uses: actions/checkout@v5
        with:
          persist-credentials: false
      - name: build the sdist
        uses: PyO3/maturin-action@v1
        with:
          command: sdist
          args: --out dist
      - name: the sdist carries the tests and the licence
        run: |
          tar tzf dist/*.tar.gz | grep -q '/LICENSE$'
          tar tzf dist/*.tar.gz | grep -q '/tests/test_api.py$'
      - uses: actions/upload-artifact@v4
        with:
          name: sdist
          path: dist

  publish:
    name: publish to PyPI
    if: startsWith(github.ref, 'refs/tags/v')
    needs: [linux, macos, windows, sdist]
    runs-on: ubuntu-22.04
    environment: pypi
    permissions:
      id-token: write  # trusted publishing
      attestations: write
      contents: read
    steps:
      - uses: actions/download-artifact@v5
        with:
          path: dist
          merge-multiple: true
      - uses: actions/attest-build-provenance@v3
        with:
          subject-path: dist/*
      - uses: pypa/gh-action-pypi-publish@release/v1
        with:
          packages-dir: dist
