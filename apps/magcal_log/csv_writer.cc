// magcal_log's CSV file (CsvWriter, logger.h).
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>

#include "logger.h"
#include "output_file.h"

namespace magcal::logger {

CsvWriter::~CsvWriter() {
  std::string ignored;
  close(&ignored);
}

bool CsvWriter::open(const std::string& path, bool force, std::string* error) {
  // Straight into the file, not a temporary: a recording in progress is on disk under
  // its own name whatever happens to this process (output_file.h).
  const int fd = magcal_apps::create_recording(path, force, error);
  if (fd < 0) return false;
  file_ = fdopen(fd, "w");
  if (file_ == nullptr) {
    *error = "cannot open '" + path + "': " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 16);
  path_ = path;
  return true;
}

void CsvWriter::put(std::string_view text) {
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size() && !failed_) {
    failed_ = true;
    write_errno_ = errno;
  }
  dirty_ = true;
}

void CsvWriter::write_comment(std::string_view text) {
  if (file_ == nullptr) return;
  std::string line = "# ";
  line += text;
  line += '\n';
  if (!header_written_ && !held_.empty()) {
    held_.push_back({std::move(line), 0.0, {}, std::nullopt});  // in its place
    return;
  }
  put(line);
}

void CsvWriter::write_sample(double time_s, const magcal_sample& sample,
                             const magcal_inertial* inertial) {
  if (file_ == nullptr) return;
  if (header_written_) {
    write_row(time_s, sample, inertial);
    return;
  }
  if (held_.empty()) held_since_s_ = time_s;
  held_.push_back({"", time_s, sample,
                   inertial != nullptr ? std::optional(*inertial) : std::nullopt});
  ++held_samples_;
  if (inertial != nullptr || held_samples_ >= kHeaderSamples)
    release_held(inertial != nullptr);
}

void CsvWriter::release_held(bool inertial_columns) {
  if (held_.empty()) return;
  has_inertial_columns_ = inertial_columns;
  has_seq_column_ = false;
  for (const Held& held : held_) {
    if (held.comment.empty()) {
      has_seq_column_ = held.sample.has_seq != 0;  // as the first sample
      break;
    }
  }
  const std::string suffix = units_.empty() ? "" : "_" + units_;
  std::string header = "t_s,mag_x" + suffix + ",mag_y" + suffix + ",mag_z" + suffix;
  if (has_seq_column_) header += ",seq";
  if (has_inertial_columns_) {
    header += ",acc_x_mps2,acc_y_mps2,acc_z_mps2,gyr_x_radps,gyr_y_radps,gyr_z_radps";
  }
  header += '\n';
  put(header);
  header_written_ = true;
  for (const Held& held : held_) {
    if (!held.comment.empty()) {
      put(held.comment);
    } else {
      write_row(held.time_s, held.sample, held.inertial ? &*held.inertial : nullptr);
    }
  }
  held_.clear();
}

void CsvWriter::write_row(double time_s, const magcal_sample& sample,
                          const magcal_inertial* inertial) {
  char row[320];
  char* p = row;
  char* const end = row + sizeof row;
  // Microseconds: the host clock's useful resolution for USB serial.
  std::to_chars_result result =
      std::to_chars(p, end, time_s, std::chars_format::fixed, 6);
  p = result.ptr;
  for (const float value : {sample.x, sample.y, sample.z}) {
    *p++ = ',';
    p = std::to_chars(p, end, value).ptr;  // shortest text that reads back exactly
  }
  if (has_seq_column_) {
    *p++ = ',';
    // A plain line in a framed stream has no sequence number: the field stays empty.
    if (sample.has_seq) p = std::to_chars(p, end, sample.seq).ptr;
  }
  if (has_inertial_columns_) {
    // A sample whose $IMU line was lost keeps empty cells (the reader's NaN).
    for (int i = 0; i < 6; ++i) {
      *p++ = ',';
      if (inertial != nullptr) {
        p = std::to_chars(p, end, i < 3 ? inertial->accel[i] : inertial->gyro[i - 3]).ptr;
      }
    }
  }
  *p++ = '\n';
  put(std::string_view(row, static_cast<std::size_t>(p - row)));
}

void CsvWriter::flush_if_due(double now_s, double period_s) {
  if (file_ == nullptr) return;
  // A slow stream without accelerometer decides its header by time, not by count.
  if (!header_written_ && !held_.empty() && now_s - held_since_s_ >= kHeaderWait_s) {
    release_held(false);
  }
  if (!dirty_ || now_s - last_flush_s_ < period_s) return;
  if (std::fflush(file_) != 0 && !failed_) {
    failed_ = true;
    write_errno_ = errno;
  }
  last_flush_s_ = now_s;
  dirty_ = false;
}

bool CsvWriter::close(std::string* error) {
  if (file_ == nullptr) return true;
  release_held(false);
  int close_errno = 0;
  const bool closed = magcal_apps::close_synced(file_, &close_errno);
  file_ = nullptr;
  magcal_apps::sync_folder_of(path_);
  if (!failed_ && closed) return true;
  // The first failure: an earlier write's, else the close's.
  *error = "writing " + path_ +
           " failed: " + std::strerror(failed_ ? write_errno_ : close_errno);
  return false;
}

}  // namespace magcal::logger
