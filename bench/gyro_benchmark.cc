// The gyroscope-aided fit (src/gyro_fit.h, docs/gyroscope.md) on the simulator's smooth
// tumble with its accelerometer and gyroscope (100 Hz, a hand turning the device):
//  - BM_FitWithGyroscope/N/0 and /N/1: fit(const Samples&) with the gyroscope off and
//    on: the whole pipeline (magnitude-only fit, accelerometer-aided attempt, and with
//    /1 the gyroscope-aided stage, src/gyro_choice.h), so the difference is its cost;
//  - BM_GyroFit/N: fit_with_gyro() alone, from the magnitude-only calibration, at
//    14,326, 143,260 and 10^6 samples (linear in N: the pairs are capped at 5000, the
//    magnitude rows are read once per round).
// Run: build/release/bench/gyro_benchmark --benchmark_repetitions=5
//        --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "aided_start.h"
#include "gyro_fit.h"
#include "magcal/fit.h"
#include "magcal/simulate.h"
#include "support/inertial_log.h"

namespace {

magcal::Samples tumble_log(std::int64_t samples) {
  magcal::SimulationOptions options;
  options.truth = magcal::thesis_truth();
  options.trajectory = magcal::Trajectory::kSmoothTumble;
  options.inertial = true;
  options.samples = samples;
  options.seed = 1;
  const magcal::Simulation sim = magcal::simulate(options);
  return magcal::test_support::inertial_log(sim.raw, sim.accel_mps2, sim.gyro_radps,
                                            sim.time_s);
}

void BM_FitWithGyroscope(benchmark::State& state) {
  const magcal::Samples samples = tumble_log(state.range(0));
  magcal::FitOptions options;
  options.gyroscope.use = state.range(1) != 0;
  for (auto _ : state) {
    const magcal::FitSummary summary = magcal::fit(samples, options);
    if (!summary.ok()) state.SkipWithError(summary.message.c_str());
    if (options.gyroscope.use && !summary.gyroscope.used)
      state.SkipWithError(summary.gyroscope.reason.c_str());
    benchmark::DoNotOptimize(summary.calibration.soft_iron.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_FitWithGyroscope)
    ->Args({14326, 0})
    ->Args({14326, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_GyroFit(benchmark::State& state) {
  namespace internal = magcal::internal;
  const magcal::Samples samples = tumble_log(state.range(0));
  magcal::FitOptions options;
  options.gyroscope.use = false;
  const magcal::FitSummary magnitude_only = magcal::fit(samples, options);
  if (!magnitude_only.ok()) state.SkipWithError(magnitude_only.message.c_str());
  const auto start = internal::joint_start(samples.raw, magnitude_only, options);
  const Eigen::VectorXd weights =
      internal::joint_weights(samples.raw, *start, magnitude_only, options);
  for (auto _ : state) {
    const internal::GyroFitResult fit =
        internal::fit_with_gyro(samples.raw, samples.gyro, samples.time_s, weights,
                                *start, internal::GyroFitOptions());
    if (!fit.ok()) state.SkipWithError(fit.message.c_str());
    benchmark::DoNotOptimize(fit.soft_iron.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_GyroFit)
    ->Arg(14326)
    ->Arg(143260)
    ->Arg(1000000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
