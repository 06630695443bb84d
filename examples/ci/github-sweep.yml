# A hilbench sweep spread over a GitHub Actions matrix, then merged (docs/sweeps.md).
# Copy it to .github/workflows/ and edit SWEEP; keep SHARDS and the matrix's list in step.
#
# One job builds hilbench once (a release build takes 10-20 min), each matrix job runs one shard
# of the grid and uploads its folder, and the merge job (needs: shard) downloads every shard's
# folder and joins them: `hilbench sweep merge` refuses, naming them, a shard that is missing,
# given twice, of another grid or that did not finish, so a partial set of artifacts cannot pass
# for the whole grid. The same shard-and-merge path runs as separate processes in
# hilbench/tests/cli_sweep.rs and through a real Slurm in tests/slurm/run.sh.
name: sweep

on:
  workflow_dispatch:

env:
  SHARDS: 4
  # SCENARIO and its grid, as `hilbench sweep` takes them.
  SWEEP: ece15 --param plant.vehicle.mass_kg=1000..1600:16 --param initial.soc=0.4..0.9:6

jobs:
  build:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - run: cargo build --locked --release -p hilbench
      - uses: actions/upload-artifact@v4
        with:
          name: hilbench
          path: target/release/hilbench

  shard:
    needs: build
    runs-on: ubuntu-latest
    strategy:
      fail-fast: false # a failed shard must not cancel the others: run it again alone
      matrix:
        shard: [0, 1, 2, 3] # 0 .. SHARDS-1
    steps:
      - uses: actions/download-artifact@v4
        with:
          name: hilbench
      - name: shard ${{ matrix.shard }} of ${{ env.SHARDS }}
        run: |
          chmod +x hilbench # artifacts do not keep the mode bits
          rc=0
          ./hilbench sweep $SWEEP --shard ${{ matrix.shard }}/$SHARDS --out shard-${{ matrix.shard }} || rc=$?
          # 1: the shard's table is complete and some points failed a verdict; the merge's exit
          # status says so. 2: bad input, a point that could not complete, or a signal.
          [ "$rc" -le 1 ]
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: shard-${{ matrix.shard }}
          path: shard-${{ matrix.shard }}

  merge:
    needs: shard
    if: always() # merge what there is: the merge itself refuses an incomplete set, saying what is missing
    runs-on: ubuntu-latest
    steps:
      - uses: actions/download-artifact@v4
        with:
          name: hilbench
      - uses: actions/download-artifact@v4
        with:
          pattern: shard-*
          path: shards # one folder per artifact: shards/shard-0, shards/shard-1, ...
      - name: merge
        run: |
          chmod +x hilbench
          ./hilbench sweep merge shards/shard-* --out merged
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: merged
          path: merged
