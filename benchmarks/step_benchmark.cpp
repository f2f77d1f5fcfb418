// Step throughput: one World::step of a flat sheet falling freely (1 cm cells, 5
// iterations, 1 substep), swept over sheet size, thread count and solver variant.
// Reports ns per constraint projection = time / (iterations x (edges + stencils)).
//
//   build/bin/crease_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "engine/src/world_state.hpp"

using namespace crease;

namespace {

// colored-gs as shipped (AVX2, banded layout on large sheets); the scalar kernels; mesh-order
// Gauss-Seidel; and colored-gs with the flat layout (every colour one range over the sheet).
enum Variant { kColoredSimd, kColoredScalar, kSerial, kColoredFlat };
const char* kVariantNames[] = {"colored-gs", "colored-gs-scalar", "serial-gs", "colored-gs-flat"};

void BM_Step(benchmark::State& state) {
  const int n = int(state.range(0));
  const int threads = int(state.range(1));
  const Variant variant = Variant(state.range(2));
  GridDesc g;
  g.sizeX = g.sizeZ = 0.01f * float(n - 1);
  g.resolutionX = g.resolutionZ = n;
  g.origin = {0, 1, 0};
  GridMesh mesh;
  makeGrid(g, &mesh);
  SheetDesc s;
  s.positions = std::move(mesh.positions);
  s.triangles = std::move(mesh.triangles);
  World world;
  world.setThreads(threads);
  SolverSettings solver;
  solver.iterations = 5;
  solver.method = variant == kSerial ? SolverMethod::kSerialGaussSeidel : SolverMethod::kColoredGaussSeidel;
  solver.vectorize = variant != kColoredScalar;
  world.state().banding = variant != kColoredFlat;
  world.setSolver(solver);
  SheetId id;
  if (!world.addSheet(s, &id).ok()) return state.SkipWithError("sheet refused");
  s = {};  // the world keeps what it needs: peak RSS then measures the engine, not this host
  world.step(1.0f / 60.0f);  // bake outside the timing
  for (auto _ : state) world.step(1.0f / 60.0f);
  const WorldInfo info = world.info();
  const double projections = double(solver.iterations) * double(info.edges + info.stencils);
  state.SetLabel(kVariantNames[variant]);
  state.counters["particles"] = double(info.particles);
  state.counters["ns_per_projection"] =
      benchmark::Counter(projections, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["colours_stretch"] = info.stretchColours;
  state.counters["colours_bend"] = info.bendColours;
}

void sweep(benchmark::internal::Benchmark* b) {
  b->ArgNames({"n", "threads", "variant"});
  for (int n : {11, 64, 128, 256, 512})
    for (int threads : {1, 2})
      for (int v : {kColoredSimd, kColoredScalar, kSerial, kColoredFlat}) {
        if (v == kSerial && threads > 1) continue;  // serial-gs is one thread by definition
        b->Args({n, threads, v});
      }
}

}  // namespace

BENCHMARK(BM_Step)->Apply(sweep)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
