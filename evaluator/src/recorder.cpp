#include "navsafe/evaluator/recorder.h"

#include "navsafe/evaluator/mcap_recorder.h"

namespace navsafe {

Status ParseRecordFormat(const std::string& name, RecordFormat* format) {
  if (name == "auto") {
    *format = RecordFormat::kAuto;
  } else if (name == "navrec") {
    *format = RecordFormat::kNavrec;
  } else if (name == "mcap") {
    *format = RecordFormat::kMcap;
  } else {
    return Status::InvalidArgument("record format '" + name + "': one of auto|navrec|mcap");
  }
  return Status::Ok();
}

RecordFormat ResolveRecordFormat(const std::string& path, RecordFormat format) {
  if (format != RecordFormat::kAuto) return format;
  const std::string ext = ".mcap";
  const bool mcap =
      path.size() >= ext.size() && path.compare(path.size() - ext.size(), ext.size(), ext) == 0;
  return mcap ? RecordFormat::kMcap : RecordFormat::kNavrec;
}

Status OpenEpisodeRecorder(const std::string& path, RecordFormat format,
                           std::unique_ptr<EpisodeRecorder>* out) {
  if (ResolveRecordFormat(path, format) == RecordFormat::kMcap) {
    auto w = std::make_unique<McapEpisodeRecorder>();
    NAVSAFE_RETURN_IF_ERROR(w->Open(path));
    *out = std::move(w);
  } else {
    auto w = std::make_unique<RecordWriter>();
    NAVSAFE_RETURN_IF_ERROR(w->Open(path));
    *out = std::move(w);
  }
  return Status::Ok();
}

}  // namespace navsafe
