// Whole-file reads for the project's inputs (configs, scenarios, maps,
// checkpoints, results). A path that names a directory, a device or a FIFO
// is refused (a config read from /dev/zero would never end; a directory
// would read as an empty file, i.e. all defaults), and so is a file larger
// than the caller's limit; each with a Status naming the path. Thread-safe.
#pragma once

#include <cstddef>
#include <string>

#include "navsafe/common/status.h"

namespace navsafe {

// Text inputs (configs, scenarios, map YAML, results): 64 MiB.
constexpr size_t kMaxTextFileBytes = size_t(64) << 20;

// Reads the regular file `path` into `out`. `what` names it in the errors
// ("config file": "<path>: cannot open config file"). NotFound when it
// cannot be opened; InvalidArgument when it is not a regular file or is
// larger than `max_bytes`; IoError when the read fails.
Status ReadWholeFile(const std::string& path, const std::string& what, size_t max_bytes,
                     std::string* out);

// Replaces `path` with `bytes` atomically: writes "<path>.tmp-<pid>" in the
// same folder, fsyncs it, renames it over `path` and fsyncs the folder. On
// any error (a full disk, a read-only folder) the temporary file is
// removed, `path` is left as it was, and the IoError names the path and the
// system's reason.
Status WriteFileAtomic(const std::string& path, const std::string& bytes);

// Makes `dir` and its parents (mkdir -p, no shell); IoError naming the folder
// when it cannot (a file of that name, no permission).
Status MakeOutDir(const std::string& dir);

}  // namespace navsafe
