// magcal_log's hint for the person holding the device: which way to turn it next, in
// words from a short list, chosen from the cells of the sphere not yet covered and held
// for a few seconds so that it can be followed.
//
// The cells are those of the live coverage (coverage.h): directions of the field in the
// sensor's frame, about the live fit's centre (or the samples' robust centre before it),
// so "+X" is the sensor's X axis. The hints, in the order they are considered:
//   "turn it slowly through every orientation"   fewer than kFewCells cells covered
//   "turn it upside down"                          the covered cells fill one hemisphere
//   "roll it about its X axis" (Y, Z)              they lie on one circle: the device
//                                                  turned about one axis only
//   "point +X along the field (down, north of the equator)" (-X, +Y, ...)
//                                                  the axis whose neighbourhood holds
//                                                  the most empty cells
#ifndef MAGCAL_APPS_MAGCAL_LOG_HINT_WORDS_H_
#define MAGCAL_APPS_MAGCAL_LOG_HINT_WORDS_H_

#include <string>
#include <vector>

namespace magcal::logger {

// Below this many covered cells the hint is to keep turning, whatever the cells.
inline constexpr int kFewCells = 5;

// The hint for the covered cells (one flag per cell, numbered as coverage_cell() does);
// "" when every cell is covered.
std::string hint_words(const std::vector<bool>& covered);

// Holds a hint for at least hold_s seconds: a new one replaces it only after that.
class HintHold {
 public:
  explicit HintHold(double hold_s = 3.0) : hold_s_(hold_s) {}
  // The hint to show at time now_s (any clock in seconds), given the newest one.
  const std::string& update(const std::string& newest, double now_s);

 private:
  double hold_s_;
  std::string shown_;
  double since_s_ = 0.0;
  bool started_ = false;
};

}  // namespace magcal::logger

#endif  // MAGCAL_APPS_MAGCAL_LOG_HINT_WORDS_H_
