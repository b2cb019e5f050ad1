// What magcal_sim's simulated device sends, without any I/O: its sample lines in the line
// protocol of magcal/protocol.h, and the bytes of each fault (faults.h). pty_device.cc
// decides when, and writes them to the pty.
#ifndef MAGCAL_APPS_MAGCAL_SIM_DEVICE_MODEL_H_
#define MAGCAL_APPS_MAGCAL_SIM_DEVICE_MODEL_H_

#include <array>
#include <cstdint>
#include <random>
#include <string>

#include "faults.h"
#include "magcal/simulate.h"

namespace magcal::sim {

enum class LineProtocol {
  kPlain,   // "x,y,z"
  kFramed,  // "$MAG,<seq>,x,y,z*HH"
};

class DeviceModel {
 public:
  // The samples follow `simulation` (its `samples` is ignored: they are simulated in
  // chunks as they are sent), framed from sequence number `first_seq`.
  DeviceModel(const SimulationOptions& simulation, LineProtocol protocol,
              std::uint32_t first_seq);

  LineProtocol protocol() const { return protocol_; }
  // The current sample's index (0-based): samples sent or consumed by faults so far.
  std::int64_t index() const { return index_; }
  // The random source of the faults: their bytes, and the stream's random faults.
  std::mt19937_64& random() { return random_; }

  // The current sample's line, with its "\r\n". A sample beyond the protocol's range (a
  // huge --offset) gives a line with a bad value, as such a device would send.
  std::string sample_line();
  // True when the simulation has an accelerometer and gyroscope (--inertial) and the
  // lines are framed: each sample line then follows its inertial_line().
  bool sends_inertial() const;
  // The current sample's "$IMU,<seq>,...*HH\r\n" line (protocol 3), sent before its
  // sample_line(); "" when !sends_inertial() or a value is beyond the protocol's range.
  std::string inertial_line();
  // The values of the last sample_line(), as floats before formatting (what the
  // firmware's on-device calibration fits).
  const std::array<float, 3>& last_sample() const { return last_sample_; }
  // The --record row ("seq,x,y,z\n", values as sent) of a line sample_line() gave; with
  // sends_inertial(), ",ax,ay,az,gx,gy,gz" as sent in `inertial` (empty when that is "").
  std::string record_row(const std::string& line, const std::string& inertial = "") const;
  // The --record file's header: "seq,x,y,z", with ",ax,ay,az,gx,gy,gz" when inertial.
  std::string record_header() const;
  // The bytes fault `kind` sends now; `number` counts the faults of that kind so far
  // (a message says it). Empty for a drop. Consumes nothing: see next_sample().
  std::string fault_bytes(FaultKind kind, std::int64_t number);
  // On to the next sample (and sequence number).
  void next_sample();

 private:
  // The chunk holding the current sample, simulated when needed.
  void ensure_chunk();

  SimulationOptions simulation_;
  LineProtocol protocol_;
  std::mt19937_64 random_;
  std::int64_t index_ = 0;
  std::uint32_t seq_ = 0;
  Simulation chunk_;
  Eigen::Index chunk_position_ = 0;
  std::int64_t chunk_count_ = 0;
  std::array<float, 3> last_sample_{};
};

}  // namespace magcal::sim

#endif  // MAGCAL_APPS_MAGCAL_SIM_DEVICE_MODEL_H_
