// How magcal writes a file made whole (a calibration, an SVG, a summary): to a temporary
// file beside the target, synced, then renamed onto it, so that a reader never sees half
// a file and a failure leaves the target as it was; an existing target is replaced only
// when asked, and never while it is a recording in progress (a file another program
// writes under an flock(), as magcal_log writes its CSV).
//
// save_calibration() (json.h) and the apps' writers (apps/common/output_file.h) both
// write through AtomicFile, so that the library and the tools follow one rule.
#ifndef MAGCAL_SRC_ATOMIC_FILE_H_
#define MAGCAL_SRC_ATOMIC_FILE_H_

#include <cstdio>
#include <string>

namespace magcal::internal {

// True when `path` names a directory entry, a dangling symlink included.
bool file_exists(const std::string& path);

// True when another descriptor holds an exclusive flock() on the regular file `path`: a
// recording in progress. Only regular files are looked at (opening a FIFO or a device has
// effects of its own).
bool recording_in_progress(const std::string& path);
// "PATH is a recording in progress (another program is writing it); choose another file".
std::string in_progress_message(const std::string& path);

// Flushes, syncs and closes `file` (a file that cannot be synced, a pipe or a terminal,
// is not an error). False, with the errno of the first failure in *error_number, when
// any step failed; the file is closed either way.
bool close_synced(std::FILE* file, int* error_number);

// Syncs the folder holding `path`, so that a new directory entry survives a power cut.
void sync_folder_of(const std::string& path);

// One file written whole: open(), write to stream(), finish(), publish().
class AtomicFile {
 public:
  enum class Published {
    kYes,         // the path now holds the file
    kExists,      // the path exists and replacing was not asked for: kept as it was
    kInProgress,  // the path is a recording in progress: kept, replacing asked or not
    kFailed,      // the rename failed (the message says why): the path is as it was
  };

  AtomicFile() = default;
  // Removes the temporary file unless it was published.
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Creates the temporary "PATH.tmp.<pid>" beside `path`. False, with *error ("cannot
  // create 'PATH': reason"), when it cannot (a missing folder, no permission).
  bool open(const std::string& path, std::string* error);
  std::FILE* stream() const { return file_; }
  // Flushes, syncs and closes the temporary. False, with *error ("cannot write 'PATH':
  // reason"), when anything written to stream() or the flush failed.
  bool finish(std::string* error);
  // Renames the finished temporary onto the path, then syncs the folder. An existing path
  // is replaced only when `replace`, and never a recording in progress. *error says why
  // for anything but kYes ("PATH exists", in_progress_message(), "cannot write 'PATH':
  // reason").
  Published publish(bool replace, std::string* error);
  // Undoes a publish() that created the path (it did not exist before): removes it.
  void withdraw();

 private:
  std::string path_;
  std::string temporary_;  // empty once published or removed
  std::FILE* file_ = nullptr;
  bool published_new_ = false;
};

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_ATOMIC_FILE_H_
