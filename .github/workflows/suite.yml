# The regression suites spread over a matrix of shards, then one merge job that recomputes
# every figure and gives the verdict (docs/deploy.md).
name: Regression suites, sharded
on:
  push:
  pull_request:
  workflow_dispatch:
env:
  SHARDS: 4
jobs:
  shard:
    runs-on: ubuntu-24.04
    container: rust:1.92-bookworm
    strategy:
      fail-fast: false
      matrix:
        shard: [1, 2, 3, 4]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/cache@v4
        with:
          path: |
            ~/.cache/hri-bench
            ~/.cargo/registry
            target
          key: hri-bench-${{ hashFiles('scripts/setup', 'Cargo.lock') }}
      - name: Packages the setup needs to start
        run: apt-get update && apt-get install -y --no-install-recommends sudo git python3 python3-venv python3-pip npm
      - name: Setup (idempotent, cached)
        run: ./scripts/setup
      - name: Build
        run: cargo build --release --locked
      - name: Test one shard
        # A failed verdict still leaves the shard's report: the merge job gives the verdict.
        run: |
          ./target/release/hri-bench test --shard ${{ matrix.shard }}/$SHARDS --report report-${{ matrix.shard }} \
            || test -f report-${{ matrix.shard }}/report.json
      - uses: actions/upload-artifact@v4
        with:
          name: report-${{ matrix.shard }}
          path: report-${{ matrix.shard }}
  merge:
    needs: shard
    if: always()
    runs-on: ubuntu-24.04
    container: rust:1.92-bookworm
    steps:
      - uses: actions/checkout@v4
      - uses: actions/cache@v4
        with:
          path: |
            ~/.cargo/registry
            target
          key: hri-bench-merge-${{ hashFiles('Cargo.lock') }}
      - name: "Build (the demo's build, without burn: merging needs none)"
        run: cargo build --release --locked -p hri-bench --no-default-features
      - uses: actions/download-artifact@v4
        with:
          pattern: report-*
          path: reports
      - name: Merge the shards
        run: ./target/release/hri-bench merge reports/report-1 reports/report-2 reports/report-3 reports/report-4 --out merged
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: hri-bench-report
          path: |
            merged/report.html
            merged/report.md
            merged/junit.xml
            merged/*.mcap
