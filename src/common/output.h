#pragma once

/// @file
/// The one output layer: every file a command writes goes through it. It lives in `common`
/// (not `report`) so that every folder above — the design-study runner included — can use it;
/// report/file_output.h forwards to it.
///
/// Rules (README "Outputs"):
/// - A target that exists and is not a regular file (a device such as /dev/null, a FIFO, a
///   socket, a directory) is refused with primer::Error naming the path and what it is. A
///   symlink is resolved and the real file it names is written (the link stays a link); a
///   dangling symlink is refused.
/// - An output that is the same file as an input of the run, or as another output of the
///   same run, is refused (existing files are compared by device and inode, files still to be
///   made by their resolved path). OutputPlan makes these checks before the work starts.
/// - A single file is written to a temporary `.<name>.primer-tmp-<pid>-XXXXXX` in the target's
///   real directory, flushed to disk and renamed over the target: a reader sees the old file
///   or the whole new one. A temporary whose process is gone (killed) is removed by the next
///   write of the same target.
/// - A run directory (several files that belong together) is built in a private staging
///   directory `.<name>.primer-staging-<pid>-XXXXXX` beside the target and swapped into place
///   in one rename at Commit(): the target is the previous complete result or the new complete
///   one, never a mix. A lock file `.<name>.primer-lock` beside it (flock, released by the
///   kernel when the process dies) makes a second run into the same directory fail at once
///   with a clear message. Leftover staging directories of killed runs are removed by the
///   next run into the same target. Nothing is ever left in /tmp.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace primer {

/// Inputs read whole (ReadTextFile: study, mechanism, plant, actuator files, a study's
/// summary and marker) larger than this are refused before parsing: 16 MiB.
inline constexpr std::uintmax_t kMaxInputFileBytes = 16u << 20;

/// A line of an input read line by line (a study's log `evaluations.jsonl`, which grows with
/// the study and has no limit on its whole size) longer than this is refused as damage: 16 MiB.
/// One record is a few kB (a validation with its flight series about 130 kB), so a longer line
/// is no record; the limit also stops an endless input (/dev/zero) without a newline.
inline constexpr std::uintmax_t kMaxInputLineBytes = 16u << 20;

/// Device and inode of an existing file (symlinks followed).
struct FileIdentity {
  std::uint64_t device = 0;  ///< st_dev
  std::uint64_t inode = 0;   ///< st_ino
  bool operator==(const FileIdentity&) const = default;
};

/// The identity of the file `path` names (following symlinks), or nullopt if there is none.
std::optional<FileIdentity> IdentityOf(const std::string& path);

/// The path an output to `path` is written to: symlinks resolved (the real file), the rest
/// made absolute and normal. @throws primer::Error for a dangling symlink.
std::string ResolveOutputPath(const std::string& path);

/// Checks that `path` can be written as a file: it does not exist or is a regular file (after
/// following symlinks), and its directory exists (or can be created) and is writable. Creates
/// missing parent directories. `option` names what the user wrote (e.g. "--out") for messages.
/// @throws primer::Error naming the option, the path and the reason.
void CheckOutputFile(const std::string& path, std::string_view option);

/// Writes `content` to `path` atomically (see the file comment), creating missing parent
/// directories and removing stale temporaries of the same target left by killed processes.
/// @throws primer::Error naming the path and the reason; no temporary remains on failure.
void WriteFileAtomically(const std::string& path, std::string_view content);

/// The files one run reads and writes, checked against each other before the work starts.
/// Add the inputs first, then each output; every Add*Output call checks at once.
class OutputPlan {
 public:
  /// Records an input. A `path` that names no existing file (a built-in name) is ignored.
  void AddInput(const std::string& path);
  /// Checks an output file (CheckOutputFile) and that it is neither an input nor another
  /// output of this plan. @throws primer::Error naming `option` and the path.
  void AddOutputFile(const std::string& path, std::string_view option);
  /// Checks an output directory: it is not a non-directory, no input lies inside it, and it
  /// is neither an output file of this plan nor inside one. Does not create it (RunDirectory
  /// does). @throws primer::Error naming `option` and the path.
  void AddOutputDirectory(const std::string& path, std::string_view option);

  /// Paths of the recorded inputs, as given.
  const std::vector<std::string>& inputs() const { return input_paths_; }

 private:
  struct Output {
    std::string resolved;
    std::string option;
    bool directory = false;
  };
  std::vector<std::string> input_paths_;
  std::vector<FileIdentity> input_ids_;
  std::vector<std::string> input_resolved_;
  std::vector<Output> outputs_;
};

/// A directory of results that appears whole or not at all (see the file comment).
/// Construct it before the work (it takes the lock and proves the target writable), write
/// the files with Write() (or into path() directly), then Commit(). Destroyed without
/// Commit() — an error, an early return — it removes its staging directory and leaves the
/// target as it was.
class RunDirectory {
 public:
  /// @param target the directory the user named (--out).
  /// @param command the command writing it, recorded in the run marker (e.g. "simulate").
  /// @param file_names the files this command writes; an existing target may be replaced only
  ///        if it is empty or holds nothing but these names, the names listed in its run
  ///        marker and the marker itself (never a directory of other files such as $HOME).
  /// @param plan if not null, checked first with AddOutputDirectory(target, option).
  /// @throws primer::Error (exit 2) if the target cannot be used, naming `option` and path;
  ///         if another run holds the lock, saying so.
  RunDirectory(const std::string& target, std::string command, std::vector<std::string> file_names,
               OutputPlan* plan = nullptr, std::string_view option = "--out");
  ~RunDirectory();
  RunDirectory(const RunDirectory&) = delete;
  RunDirectory& operator=(const RunDirectory&) = delete;

  /// The staging directory (private to this run until Commit()).
  const std::string& path() const { return staging_; }
  /// path()/name.
  std::string PathOf(std::string_view name) const;
  /// Writes path()/name (a plain name, no '/'). @throws primer::Error if it cannot.
  void Write(std::string_view name, std::string_view content);
  /// Writes the run marker, flushes everything and renames the staging directory into place
  /// (an existing target is swapped out in the same step and then removed).
  /// @throws primer::Error if it cannot; the previous target is then left as it was.
  void Commit();
  /// The resolved target directory.
  const std::string& target() const { return target_; }

  /// Name of the marker file in every committed run directory.
  static constexpr const char* kMarkerName = ".primer-run";

 private:
  std::string target_;
  std::string command_;
  std::vector<std::string> file_names_;
  std::string staging_;
  int lock_fd_ = -1;
  bool committed_ = false;
};

}  // namespace primer
