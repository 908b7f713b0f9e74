// An MCAP file writer (https://mcap.dev/spec, format version 0): the
// container Foxglove, rosbag2 and the mcap CLI read. Generic: it knows
// schemas, channels and message bytes, not what they mean (navsafe's episode
// recorder on top of it is navsafe/evaluator/mcap_recorder.h).
//
// What it writes:
//   magic, Header, [Schema | Channel | Metadata | Chunk + Message Index ...],
//   Data End, summary (Schema, Channel, Metadata Index, Chunk Index,
//   Statistics groups), Summary Offset records, Footer, magic.
// Messages go into uncompressed chunks (the chunk's "compression" is "")
// with a Message Index per channel after each chunk, so readers can seek by
// time and topic; every CRC of the format is filled in (chunk, data section,
// summary). No compression: a reader needs no decompressor, and the
// project does not depend on zstd or lz4.
//
// Durability: the file is written as "<path>.partial" (a device or FIFO such
// as /dev/stdout: in place) and renamed to `path`
// by a successful Close(), after an fsync. Flush() closes the open chunk
// and hands the bytes to the kernel, so a crash leaves a .partial file whose
// finished chunks a streaming reader (or `mcap recover`) still reads; `path`
// itself only ever holds a complete file. The first write error is sticky:
// every later call returns it, and Close() then leaves the .partial file in
// place and says so.
//
// Not thread-safe: one writer per thread.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "navsafe/common/status.h"

namespace navsafe {
namespace mcap {

// "\x89MCAP0\r\n": the first and last 8 bytes of every MCAP file.
inline constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

// Record opcodes (the spec's "Records" section).
enum class Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// CRC-32 as the format uses it (ISO-HDLC: zlib's crc32). `crc` continues a
// running value (0 to start).
uint32_t Crc32(const void* data, size_t size, uint32_t crc = 0);

using KeyValues = std::map<std::string, std::string>;

struct WriterOptions {
  // Header.profile: "" (none) or a well-known profile ("ros2" requires every
  // channel to be "cdr"). Default: none.
  std::string profile;
  // Header.library: the writer's name and version, free-form.
  std::string library = "navsafe";
  // A chunk is closed once its records reach this many bytes (and at every
  // Flush()). Default 1 MiB; at least 1.
  uint64_t chunk_size_bytes = uint64_t(1) << 20;
};

class Writer {
 public:
  Writer() = default;
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  // Without a successful Close() the .partial file stays on disk.
  ~Writer();

  // Creates "<path>.partial" (replacing one left by an earlier run) and
  // writes the magic and the Header. IoError naming the path when it cannot.
  Status Open(const std::string& path, const WriterOptions& options = WriterOptions());

  // A schema (`encoding` e.g. "ros2msg", "jsonschema"; `data` its text) ->
  // *id (1, 2, ...). Written to the data section at once.
  Status AddSchema(const std::string& name, const std::string& encoding, const std::string& data,
                   uint16_t* id);
  // A channel on `topic` whose messages are `message_encoding` ("cdr",
  // "json") of schema `schema_id` (0: none) -> *id (0, 1, ...).
  Status AddChannel(uint16_t schema_id, const std::string& topic,
                    const std::string& message_encoding, const KeyValues& metadata, uint16_t* id);
  // A Metadata record (name and key-value pairs), indexed in the summary.
  Status AddMetadata(const std::string& name, const KeyValues& metadata);
  // One message on `channel_id`: log and publish time in ns. The sequence
  // number is the channel's message count so far.
  Status WriteMessage(uint16_t channel_id, uint64_t log_time_ns, uint64_t publish_time_ns,
                      const void* data, size_t size);
  // Closes the open chunk (if any) and flushes the file to the kernel.
  Status Flush();
  // Ends the data section, writes the summary and the footer, fsyncs and
  // renames "<path>.partial" to `path`. After an earlier error: returns it,
  // closes the file and leaves the .partial file (the message says so).
  // A second Close() is a no-op.
  Status Close();

  const std::string& path() const { return path_; }
  // Where the bytes go until Close(): "<path>.partial", or `path` itself
  // when it is a device or a FIFO (written in place, not renamed).
  std::string partial_path() const { return direct_ ? path_ : path_ + ".partial"; }
  uint64_t message_count() const { return message_count_; }
  uint32_t chunk_count() const { return static_cast<uint32_t>(chunk_indexes_.size()); }
  // Bytes written to the file so far.
  uint64_t offset() const { return offset_; }

 private:
  struct SchemaRec {
    uint16_t id;
    std::string name, encoding, data;
  };
  struct ChannelRec {
    uint16_t id, schema_id;
    std::string topic, encoding;
    KeyValues metadata;
    uint64_t messages = 0;
  };
  struct ChunkIndexRec {
    uint64_t start_ns, end_ns, chunk_offset, chunk_length;
    std::vector<std::pair<uint16_t, uint64_t>> index_offsets;
    uint64_t index_length, records_size;
  };
  struct MetadataIndexRec {
    uint64_t offset, length;
    std::string name;
  };

  Status Fail(const std::string& what);
  Status Emit(const std::string& bytes, bool data_section);
  Status CloseChunk();
  Status WriteSummaryAndFooter();

  std::FILE* file_ = nullptr;
  std::string path_;
  WriterOptions options_;
  Status error_;
  bool closed_ = false;
  bool direct_ = false;  // path is a device or FIFO: no .partial, no rename
  uint64_t offset_ = 0;
  uint32_t data_crc_ = 0;  // magic, header and data section so far
  std::vector<SchemaRec> schemas_;
  std::vector<ChannelRec> channels_;
  std::vector<MetadataIndexRec> metadata_indexes_;
  std::vector<ChunkIndexRec> chunk_indexes_;
  uint64_t message_count_ = 0;
  uint64_t start_ns_ = 0, end_ns_ = 0;
  // The open chunk: its records, time span and per-channel message offsets.
  std::string chunk_;
  uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  bool chunk_has_messages_ = false;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index_;
};

// What a reader knows of a channel (its record and its schema's).
struct ChannelInfo {
  uint16_t id = 0;
  std::string topic, message_encoding;
  std::string schema_name, schema_encoding;  // empty without a schema
};

// One message as read; `data` is valid during the callback only.
struct MessageView {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time_ns = 0, publish_time_ns = 0;
  const char* data = nullptr;
  size_t size = 0;
};

using MessageFn = std::function<Status(const ChannelInfo&, const MessageView&)>;

// Reads the MCAP file `path` from the start and hands every message, in
// file order, to `fn` (a non-ok return stops the read and is returned),
// checking each chunk's CRC. It reads what this writer writes and any file
// with uncompressed chunks (a compressed chunk is InvalidArgument); it
// stops at Data End. A file cut short (a killed run's .partial) ends at the
// last whole record (a record longer than the rest of the file counts as
// cut): *truncated (may be null) is set, no error. A regular file. NotFound:
// cannot open; Corrupt: not MCAP, a CRC mismatch, a message on an unknown
// channel, a record too long for its chunk. Streams: memory is one chunk.
Status ReadMessages(const std::string& path, const MessageFn& fn, bool* truncated = nullptr);

// True when the file at `path` starts with the MCAP magic.
bool IsMcapFile(const std::string& path);

}  // namespace mcap
}  // namespace navsafe
