#include "output_file.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "atomic_file.h"

namespace magcal_apps {
namespace {

std::string reason(int error_number) { return std::strerror(error_number); }

bool is_regular(int fd) {
  struct stat info {};
  return fstat(fd, &info) == 0 && S_ISREG(info.st_mode);
}

using magcal::internal::in_progress_message;
using magcal::internal::recording_in_progress;

}  // namespace

std::string exists_message(const std::string& path) {
  return path + " exists; use --force to overwrite it";
}

bool file_exists(const std::string& path) { return magcal::internal::file_exists(path); }

bool check_new_output(const std::string& path, bool force, std::string* error) {
  if (!force && file_exists(path)) {
    *error = exists_message(path);
    return false;
  }
  if (recording_in_progress(path)) {
    *error = in_progress_message(path);
    return false;
  }
  return true;
}
int create_recording(const std::string& path, bool force, std::string* error) {
  // O_EXCL: never replace a file without --force, even one created since the check.
  // With force, no O_TRUNC: the file is truncated only once it is known not to be
  // another recording in progress.
  const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | O_NOCTTY | (force ? 0 : O_EXCL);
  const int fd = ::open(path.c_str(), flags, 0644);
  if (fd < 0) {
    const int e = errno;
    *error =
        e == EEXIST ? exists_message(path) : "cannot create '" + path + "': " + reason(e);
    return -1;
  }
  if (is_regular(fd)) {
    if (flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK) {
      close(fd);
      *error = in_progress_message(path);
      return -1;
    }
    if (force && ftruncate(fd, 0) != 0) {
      const int e = errno;
      close(fd);
      *error = "cannot create '" + path + "': " + reason(e);
      return -1;
    }
  }
  return fd;
}

bool close_synced(std::FILE* file, int* error_number) {
  return magcal::internal::close_synced(file, error_number);
}

void sync_folder_of(const std::string& path) { magcal::internal::sync_folder_of(path); }

// ---- AtomicFile ---------------------------------------------------------------------

AtomicFile::AtomicFile() : file_(std::make_unique<magcal::internal::AtomicFile>()) {}
AtomicFile::~AtomicFile() = default;
AtomicFile::AtomicFile(AtomicFile&&) noexcept = default;
AtomicFile& AtomicFile::operator=(AtomicFile&&) noexcept = default;

bool AtomicFile::open(const std::string& path, std::string* error) {
  path_ = path;
  return file_->open(path, error);
}

std::FILE* AtomicFile::stream() const { return file_->stream(); }

bool AtomicFile::finish(std::string* error) { return file_->finish(error); }

bool AtomicFile::publish(bool force, std::string* error) {
  using Published = magcal::internal::AtomicFile::Published;
  const Published published = file_->publish(force, error);
  if (published == Published::kExists) *error = exists_message(path_);
  return published == Published::kYes;
}

void AtomicFile::withdraw() { file_->withdraw(); }

// ---- write_outputs ------------------------------------------------------------------

bool write_outputs(const std::vector<OutputText>& outputs, bool force,
                   std::string* error) {
  std::vector<AtomicFile> files(outputs.size());
  std::string why;
  auto failed = [&](const OutputText& output) {
    *error = output.label.empty() ? why : output.label + ": " + why;
    return false;
  };
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const OutputText& output = outputs[i];
    if (!files[i].open(output.path, &why)) return failed(output);
    std::fwrite(output.text.data(), 1, output.text.size(), files[i].stream());
    if (!files[i].finish(&why)) return failed(output);
  }
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    if (!files[i].publish(force, &why)) {
      for (std::size_t j = 0; j < i; ++j) files[j].withdraw();
      return failed(outputs[i]);
    }
  }
  return true;
}

}  // namespace magcal_apps
