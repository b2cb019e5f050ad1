#include "atomic_file.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace magcal::internal {
namespace {

std::string reason(int error_number) { return std::strerror(error_number); }

// rename() that never replaces `to`: false with errno EEXIST when it exists.
bool rename_without_replacing(const std::string& from, const std::string& to) {
  if (renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) {
    return true;
  }
  if (errno != EINVAL && errno != ENOSYS) return false;
  // A filesystem without RENAME_NOREPLACE: a hard link fails with EEXIST just as well.
  if (link(from.c_str(), to.c_str()) == 0) {
    unlink(from.c_str());
    return true;
  }
  if (errno != EPERM && errno != EOPNOTSUPP) return false;
  // No hard links either (FAT): check, then rename, the best such a filesystem allows.
  if (file_exists(to)) {
    errno = EEXIST;
    return false;
  }
  return std::rename(from.c_str(), to.c_str()) == 0;
}

}  // namespace

bool file_exists(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(std::filesystem::symlink_status(path, ec));
}

bool recording_in_progress(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return false;
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return false;  // not readable: the rename or the open then says why
  const bool locked = flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  close(fd);  // also releases the lock just taken
  return locked;
}

std::string in_progress_message(const std::string& path) {
  return path + " is a recording in progress (another program is writing it); choose " +
         "another file";
}

bool close_synced(std::FILE* file, int* error_number) {
  bool ok = true;
  auto failed = [&] {
    if (ok) *error_number = errno;
    ok = false;
  };
  if (std::fflush(file) != 0) failed();
  if (fsync(fileno(file)) != 0 && errno != EINVAL) failed();  // EINVAL: a pipe, a tty
  if (std::fclose(file) != 0) failed();
  return ok;
}

void sync_folder_of(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  const std::string folder = slash == std::string::npos ? "." : path.substr(0, slash + 1);
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    fsync(fd);
    close(fd);
  }
}

AtomicFile::~AtomicFile() {
  if (file_ != nullptr) std::fclose(file_);
  if (!temporary_.empty()) unlink(temporary_.c_str());
}

bool AtomicFile::open(const std::string& path, std::string* error) {
  path_ = path;
  const std::string stem = path + ".tmp." + std::to_string(getpid());
  int fd = -1;
  // A stale temporary of an earlier process with this pid is left alone: try the next.
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    temporary_ = attempt == 0 ? stem : stem + "." + std::to_string(attempt);
    fd = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) {
    *error = "cannot create '" + path + "': " + reason(errno);
    temporary_.clear();
    return false;
  }
  file_ = fdopen(fd, "w");
  if (file_ == nullptr) {
    *error = "cannot create '" + path + "': " + reason(errno);
    close(fd);
    return false;
  }
  return true;
}

bool AtomicFile::finish(std::string* error) {
  // A write that failed earlier left the error flag, not necessarily its errno.
  const bool written = std::ferror(file_) == 0;
  int e = EIO;
  const bool closed = close_synced(file_, &e);
  file_ = nullptr;
  if (written && closed) return true;
  *error = "cannot write '" + path_ + "': " + reason(e);
  return false;
}

AtomicFile::Published AtomicFile::publish(bool replace, std::string* error) {
  if (recording_in_progress(path_)) {
    *error = in_progress_message(path_);
    return Published::kInProgress;
  }
  const bool existed = file_exists(path_);
  const bool renamed = replace ? std::rename(temporary_.c_str(), path_.c_str()) == 0
                               : rename_without_replacing(temporary_, path_);
  if (!renamed) {
    if (errno == EEXIST) {
      *error = path_ + " exists";
      return Published::kExists;
    }
    *error = "cannot write '" + path_ + "': " + reason(errno);
    return Published::kFailed;
  }
  temporary_.clear();
  published_new_ = !existed;
  sync_folder_of(path_);
  return Published::kYes;
}

void AtomicFile::withdraw() {
  if (published_new_) unlink(path_.c_str());
  published_new_ = false;
}

}  // namespace magcal::internal
