// magcal_sim's flags for the smooth trajectories, the model-error scenarios (issue 12)
// and the accelerometer and gyroscope (issue 13): SimulationOptions' fields of those
// names (simulate.h), documented in docs/magcal_sim.md.
#ifndef MAGCAL_APPS_MAGCAL_SIM_SCENARIO_FLAGS_H_
#define MAGCAL_APPS_MAGCAL_SIM_SCENARIO_FLAGS_H_

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "magcal/simulate.h"

namespace magcal::sim {

// The flags that take a vector (X,Y,Z) or another unit, before they are copied into
// the options.
struct ScenarioFlags {
  std::vector<double> lever_arm_m;
  std::vector<double> offset_drift;
  std::vector<double> gyro_bias_radps;
  std::vector<double> misalignment_deg;  // body_R_mag as angle-axis, degrees
  double mag_delay_ms = 0.0;             // mag_delay_s in milliseconds
};

// Adds the flags; the scalar ones write into *options directly.
void add_scenario_flags(CLI::App* app, ScenarioFlags* flags, SimulationOptions* options);

// Copies the vector and millisecond flags into *options.
void apply_scenario_flags(const ScenarioFlags& flags, SimulationOptions* options);

// The scenario's settings and extra truth as '#' comment lines (for --style full):
// nothing for the defaults.
void write_scenario_comments(std::FILE* out, const SimulationOptions& options,
                             const Simulation& simulation);

}  // namespace magcal::sim

#endif  // MAGCAL_APPS_MAGCAL_SIM_SCENARIO_FLAGS_H_
