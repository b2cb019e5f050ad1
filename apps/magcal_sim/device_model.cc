#include "device_model.h"

#include <algorithm>
#include <cstdio>

#include "magcal/protocol.h"

namespace magcal::sim {
namespace {

// 5 to 60 bytes and '\n'. The first byte cannot start a number, '#', '$' or blank:
// garbage for certain.
std::string garbage_line(std::mt19937_64& random) {
  std::uniform_int_distribution<int> first(0x80, 0xFF);
  std::uniform_int_distribution<int> any(0x01, 0xFF);
  std::uniform_int_distribution<int> length(5, 60);
  std::string bytes(1, static_cast<char>(first(random)));
  for (int i = length(random); i > 1; --i) {
    char c;
    do {
      c = static_cast<char>(any(random));
    } while (c == '\n');
    bytes += c;
  }
  return bytes + '\n';
}

// 150 to 400 printable bytes and "\r\n": too long for the protocol.
std::string long_line(std::mt19937_64& random) {
  std::uniform_int_distribution<int> printable(0x21, 0x7E);
  std::uniform_int_distribution<int> length(150, 400);
  std::string bytes;
  for (int i = length(random); i > 0; --i) bytes += static_cast<char>(printable(random));
  return bytes + "\r\n";
}

// `line` with "nan" for x: in a frame, correctly checksummed, so only the value is bad.
std::string bad_value_line(const std::string& line, LineProtocol protocol) {
  if (protocol == LineProtocol::kPlain) return "nan" + line.substr(line.find(','));
  const std::size_t x_begin = line.find(',', 5) + 1;
  const std::size_t x_end = line.find(',', x_begin);
  const std::string body =
      line.substr(1, x_begin - 1) + "nan" + line.substr(x_end, line.find('*') - x_end);
  char hex[3];
  std::snprintf(hex, sizeof hex, "%02X",
                magcal_protocol_checksum(body.data(), body.size()));
  return "$" + body + "*" + hex + "\r\n";
}

}  // namespace

DeviceModel::DeviceModel(const SimulationOptions& simulation, LineProtocol protocol,
                         std::uint32_t first_seq)
    : simulation_(simulation),
      protocol_(protocol),
      random_(simulation.seed ^ 0x5eedULL),
      seq_(first_seq) {}

void DeviceModel::ensure_chunk() {
  if (chunk_.raw.cols() == 0 || chunk_position_ >= chunk_.raw.cols()) {
    SimulationOptions simulation = simulation_;
    // Chunks of 10000: memory stays small however long the stream.
    simulation.samples = 10000;
    simulation.seed = simulation_.seed + static_cast<std::uint64_t>(chunk_count_++);
    chunk_ = simulate(simulation);
    chunk_position_ = 0;
  }
}

bool DeviceModel::sends_inertial() const {
  return simulation_.inertial && protocol_ == LineProtocol::kFramed;
}

std::string DeviceModel::inertial_line() {
  if (!sends_inertial()) return "";
  ensure_chunk();
  if (chunk_.accel_mps2.cols() != chunk_.raw.cols()) return "";
  magcal_inertial inertial{};
  inertial.seq = seq_;
  for (int i = 0; i < 3; ++i) {
    inertial.accel[i] = static_cast<float>(chunk_.accel_mps2(i, chunk_position_));
    inertial.gyro[i] = static_cast<float>(chunk_.gyro_radps(i, chunk_position_));
  }
  char line[MAGCAL_PROTOCOL_MAX_INERTIAL_FORMATTED + 1];
  const std::size_t n = magcal_protocol_format_inertial(line, sizeof line, &inertial);
  return std::string(line, n);
}

std::string DeviceModel::record_header() const {
  return sends_inertial() ? "seq,x,y,z,ax,ay,az,gx,gy,gz\n" : "seq,x,y,z\n";
}

std::string DeviceModel::sample_line() {
  ensure_chunk();
  const float x = static_cast<float>(chunk_.raw(0, chunk_position_));
  const float y = static_cast<float>(chunk_.raw(1, chunk_position_));
  const float z = static_cast<float>(chunk_.raw(2, chunk_position_));
  last_sample_ = {x, y, z};
  char line[MAGCAL_PROTOCOL_MAX_FORMATTED + 1];
  const std::size_t n =
      protocol_ == LineProtocol::kFramed
          ? magcal_protocol_format_framed(line, sizeof line, seq_, x, y, z)
          : magcal_protocol_format_plain(line, sizeof line, x, y, z);
  if (n == 0) {
    return protocol_ == LineProtocol::kFramed ? "$MAG,0,out-of-range*00\r\n"
                                              : "out-of-range\r\n";
  }
  return std::string(line, n);
}

std::string DeviceModel::record_row(const std::string& line,
                                    const std::string& inertial) const {
  // Strip "$MAG," and "*HH\r\n", or prefix the index to "x,y,z".
  if (protocol_ == LineProtocol::kPlain) {
    return std::to_string(index_) + "," + line.substr(0, line.size() - 2) + '\n';
  }
  std::string row = line.substr(5, line.size() - 10);
  if (sends_inertial()) {
    // The values of "$IMU,<seq>,<six values>*HH\r\n", or six empty cells.
    const std::size_t values = inertial.find(',', 5);
    row += inertial.empty() ? ",,,,,,"
                            : inertial.substr(values, inertial.size() - 5 - values);
  }
  return row + '\n';
}

std::string DeviceModel::fault_bytes(FaultKind kind, std::int64_t number) {
  switch (kind) {
    case FaultKind::kGarbage:
      return garbage_line(random_);
    case FaultKind::kLong:
      return long_line(random_);
    case FaultKind::kChecksum: {
      std::string bytes = sample_line();
      if (protocol_ == LineProtocol::kFramed) {
        char& digit = bytes[bytes.size() - 3];  // low hex digit of the checksum
        digit = digit == '0' ? '1' : '0';
      }
      return bytes;
    }
    case FaultKind::kPartial: {
      const std::string line = sample_line();
      // A cut anywhere in a frame is detectable; a plain line only before its last
      // value (past that it still parses, with a wrong value).
      const std::size_t limit =
          protocol_ == LineProtocol::kFramed ? line.size() - 3 : line.rfind(',') + 1;
      std::uniform_int_distribution<std::size_t> cut(1, std::max<std::size_t>(1, limit));
      return line.substr(0, cut(random_)) + "\r\n";
    }
    case FaultKind::kValue:
      return bad_value_line(sample_line(), protocol_);
    case FaultKind::kMessage:
      return "# magcal_sim: message " + std::to_string(number) + " before sample " +
             std::to_string(index_) + "\r\n";
    case FaultKind::kHangUp: {
      const std::string line = sample_line();
      return line.substr(0, line.size() / 2);
    }
    case FaultKind::kDrop:
    case FaultKind::kCount:
      break;
  }
  return "";
}

void DeviceModel::next_sample() {
  ++index_;
  ++seq_;
  ++chunk_position_;
}

}  // namespace magcal::sim
