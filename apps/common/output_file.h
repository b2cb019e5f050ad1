// The files the apps write: one --force rule and one atomic writer.
//
// The rule, in every app and for every file:
//  - an existing file (a dangling symlink too) is never replaced without --force; the
//    message is exists_message();
//  - a recording in progress is never lost: a recording holds a lock on its file while it
//    is written, and no app replaces or truncates a locked file, --force or not.
// Each app checks its outputs with check_new_output() before the work that feeds them
// (reading, fitting, recording); the writers apply the rule again when they create the
// file, so a file that appears in between is not replaced either.
//
// Two ways of writing:
//  - Outputs made whole (a calibration, an SVG, a summary, a simulated log): written to a
//    temporary file beside the target, synced, then renamed onto it (AtomicFile,
//    write_outputs()). A reader never sees half a file, and a failure leaves the target
//    as it was.
//  - Recordings (magcal_log's CSV, magcal_sim's --record): written as the data arrives,
//    straight into the target (create_recording()), so that what was recorded is on disk
//    under its own name whatever happens to the program.
// The atomic writer is the library's (src/atomic_file.h, which save_calibration() in
// magcal/json.h uses too): this layer adds the apps' --force wording.
#ifndef MAGCAL_APPS_COMMON_OUTPUT_FILE_H_
#define MAGCAL_APPS_COMMON_OUTPUT_FILE_H_

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace magcal::internal {
class AtomicFile;
}

namespace magcal_apps {

// "PATH exists; use --force to overwrite it".
std::string exists_message(const std::string& path);

// True when `path` names a directory entry, a dangling symlink included.
bool file_exists(const std::string& path);

// The rule, checked before the work: false, with the reason in *error, when `path`
// exists and not `force`, or when it is a recording in progress.
bool check_new_output(const std::string& path, bool force, std::string* error);

// Creates `path` for a recording and locks it for as long as the descriptor is open:
// exclusively, or with `force` over an existing file (truncated) unless that is itself a
// recording in progress. Returns the descriptor (write-only, close-on-exec), or -1 with
// *error ("PATH exists; use --force...", "cannot create 'PATH': reason").
int create_recording(const std::string& path, bool force, std::string* error);

// Flushes, syncs and closes `file` (a file that cannot be synced, a pipe or a terminal,
// is not an error). False, with the errno of the first failure in *error_number, when
// any step failed; the file is closed either way.
bool close_synced(std::FILE* file, int* error_number);

// Syncs the folder holding `path`, so that a new directory entry survives a power cut.
void sync_folder_of(const std::string& path);

// One output written whole: open(), write to stream(), finish(), publish().
class AtomicFile {
 public:
  AtomicFile();
  // Removes the temporary file unless it was published.
  ~AtomicFile();
  AtomicFile(AtomicFile&&) noexcept;
  AtomicFile& operator=(AtomicFile&&) noexcept;

  // Creates the temporary "PATH.tmp.<pid>" beside `path`. False, with *error ("cannot
  // create 'PATH': reason"), when it cannot (a missing folder, no permission).
  bool open(const std::string& path, std::string* error);
  std::FILE* stream() const;
  // Flushes, syncs and closes the temporary. False, with *error ("cannot write 'PATH':
  // reason"), when anything written to stream() or the flush failed.
  bool finish(std::string* error);
  // Renames the finished temporary onto the path, then syncs the folder. Without `force`
  // an existing path is kept (false, with exists_message()); with it the path is
  // replaced, unless it is a recording in progress.
  bool publish(bool force, std::string* error);
  // Undoes a publish() that created the path (it did not exist before): removes it.
  void withdraw();

 private:
  std::string path_;
  std::unique_ptr<magcal::internal::AtomicFile> file_;
};

// One output of write_outputs(): `label` ("-o", "--plot"; may be empty) starts its
// messages.
struct OutputText {
  std::string label;
  std::string path;
  std::string text;
};

// Writes every one of `outputs`, or none: each is written and synced as a temporary
// file first, and only then are they published, in order. On a failure, the
// temporaries are removed and the outputs already published new are withdrawn (a file
// replaced with `force` cannot be put back), and *error says which output and why.
bool write_outputs(const std::vector<OutputText>& outputs, bool force,
                   std::string* error);

}  // namespace magcal_apps

#endif  // MAGCAL_APPS_COMMON_OUTPUT_FILE_H_
