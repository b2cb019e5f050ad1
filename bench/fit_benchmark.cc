// Whole-pipeline benchmarks (targets and measured figures: bench/README.md):
//  - BM_Pipeline/14326: parse CSV text + algebraic fit + refinement + covariance and the
//    predicted heading error, the thesis's example size. Target <= 20 ms wall time on a
//    2-core machine.
//  - BM_Fit/N for N = 10^3 .. 10^6: fit() alone on simulated samples, to show how the
//    time grows. Target for 10^6: <= 1.5 s (peak memory <= 300 B per sample:
//    bench/time_magcal_fit.sh).
// Run: build/release/bench/fit_benchmark --benchmark_repetitions=5
//        --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <sstream>
#include <string>

#include "magcal/fit.h"
#include "magcal/read.h"
#include "magcal/simulate.h"

namespace {

magcal::Simulation simulated(std::int64_t samples) {
  magcal::SimulationOptions options;
  options.truth = magcal::thesis_truth();
  options.samples = samples;
  options.seed = 1;
  return magcal::simulate(options);
}

std::string as_csv(const Eigen::Matrix3Xd& raw) {
  std::string text = "mag_x_uT,mag_y_uT,mag_z_uT\n";
  char line[96];
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    std::snprintf(line, sizeof(line), "%.2f,%.2f,%.2f\n", raw(0, i), raw(1, i),
                  raw(2, i));
    text += line;
  }
  return text;
}

void BM_Pipeline(benchmark::State& state) {
  const std::string text = as_csv(simulated(state.range(0)).raw);
  for (auto _ : state) {
    std::istringstream input(text);
    magcal::Samples samples;
    const magcal::ReadReport report = magcal::read_samples(input, {}, &samples);
    if (!report.ok()) state.SkipWithError(report.message.c_str());
    const magcal::FitSummary summary = magcal::fit(samples.raw, magcal::FitOptions());
    if (!summary.ok()) state.SkipWithError(summary.message.c_str());
    benchmark::DoNotOptimize(summary.calibration.soft_iron.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_Pipeline)->Arg(14326)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Fit(benchmark::State& state) {
  const Eigen::Matrix3Xd raw = simulated(state.range(0)).raw;
  for (auto _ : state) {
    const magcal::FitSummary summary = magcal::fit(raw, magcal::FitOptions());
    if (!summary.ok()) state.SkipWithError(summary.message.c_str());
    benchmark::DoNotOptimize(summary.calibration.soft_iron.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_Fit)
    ->RangeMultiplier(10)
    ->Range(1000, 1000000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
