#include "navsafe/common/mcap.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <memory>

namespace navsafe {
namespace mcap {

uint32_t Crc32(const void* data, size_t size, uint32_t crc) {
  const auto* p = static_cast<const Bytef*>(data);
  // zlib takes uInt lengths: feed very large buffers in pieces.
  while (size > 0) {
    const uInt n = size > (1u << 30) ? (1u << 30) : static_cast<uInt>(size);
    crc = static_cast<uint32_t>(crc32(crc, p, n));
    p += n;
    size -= n;
  }
  return crc;
}

namespace {

// Little-endian serialisation of the spec's field types.
void U8(std::string* o, uint8_t v) { o->push_back(static_cast<char>(v)); }
void U16(std::string* o, uint16_t v) {
  for (int i = 0; i < 2; ++i) o->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void U32(std::string* o, uint32_t v) {
  for (int i = 0; i < 4; ++i) o->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void U64(std::string* o, uint64_t v) {
  for (int i = 0; i < 8; ++i) o->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void Str(std::string* o, const std::string& s) {
  U32(o, static_cast<uint32_t>(s.size()));
  o->append(s);
}
void Map(std::string* o, const KeyValues& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    Str(&body, k);
    Str(&body, v);
  }
  Str(o, body);
}
// <opcode><uint64 content length><content>
std::string Record(Op op, const std::string& content) {
  std::string r;
  r.reserve(9 + content.size());
  U8(&r, static_cast<uint8_t>(op));
  U64(&r, content.size());
  r.append(content);
  return r;
}

std::string SchemaContent(uint16_t id, const std::string& name, const std::string& encoding,
                          const std::string& data) {
  std::string c;
  U16(&c, id);
  Str(&c, name);
  Str(&c, encoding);
  Str(&c, data);  // uint32 length-prefixed bytes
  return c;
}

std::string ChannelContent(uint16_t id, uint16_t schema_id, const std::string& topic,
                           const std::string& encoding, const KeyValues& metadata) {
  std::string c;
  U16(&c, id);
  U16(&c, schema_id);
  Str(&c, topic);
  Str(&c, encoding);
  Map(&c, metadata);
  return c;
}

}  // namespace

Writer::~Writer() {
  if (file_) std::fclose(file_);
}

Status Writer::Fail(const std::string& what) {
  if (error_.ok()) {
    error_ = Status::IoError(partial_path() + ": " + what +
                             (errno ? std::string(": ") + std::strerror(errno) : std::string()));
  }
  return error_;
}

Status Writer::Emit(const std::string& bytes, bool data_section) {
  if (!error_.ok()) return error_;
  if (!file_) return Status::IoError(path_ + ": MCAP file is not open");
  errno = 0;
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) {
    return Fail("MCAP write failed (disk full?)");
  }
  if (data_section) data_crc_ = Crc32(bytes.data(), bytes.size(), data_crc_);
  offset_ += bytes.size();
  return Status::Ok();
}

Status Writer::Open(const std::string& path, const WriterOptions& options) {
  if (file_) return Status::Internal(path_ + ": MCAP writer already open");
  if (path.empty()) return Status::InvalidArgument("MCAP file: empty path");
  if (options.chunk_size_bytes < 1) {
    return Status::InvalidArgument(path + ": MCAP chunk_size_bytes must be >= 1");
  }
  path_ = path;
  options_ = options;
  error_ = Status::Ok();
  closed_ = false;
  // A device or a FIFO (/dev/stdout, /dev/full) is written in place.
  struct stat sb;
  direct_ = ::stat(path.c_str(), &sb) == 0 && !S_ISREG(sb.st_mode);
  if (direct_ && S_ISDIR(sb.st_mode)) {
    return Status::InvalidArgument(path + ": is a folder, not an MCAP file");
  }
  errno = 0;
  file_ = std::fopen(partial_path().c_str(), "wb");
  if (!file_) {
    return Status::IoError(partial_path() +
                           ": cannot open MCAP file for writing: " + std::strerror(errno));
  }
  std::string head(kMagic, sizeof(kMagic));
  std::string h;
  Str(&h, options.profile);
  Str(&h, options.library);
  head += Record(Op::kHeader, h);
  return Emit(head, true);
}

Status Writer::AddSchema(const std::string& name, const std::string& encoding,
                         const std::string& data, uint16_t* id) {
  if (!error_.ok()) return error_;
  if (schemas_.size() >= 0xfffe) return Status::InvalidArgument(path_ + ": too many MCAP schemas");
  const auto sid = static_cast<uint16_t>(schemas_.size() + 1);  // 0 means "no schema"
  NAVSAFE_RETURN_IF_ERROR(
      Emit(Record(Op::kSchema, SchemaContent(sid, name, encoding, data)), true));
  schemas_.push_back({sid, name, encoding, data});
  *id = sid;
  return Status::Ok();
}

Status Writer::AddChannel(uint16_t schema_id, const std::string& topic,
                          const std::string& message_encoding, const KeyValues& metadata,
                          uint16_t* id) {
  if (!error_.ok()) return error_;
  if (schema_id > schemas_.size()) {
    return Status::InvalidArgument(path_ + ": channel " + topic + " names unknown schema " +
                                   std::to_string(schema_id));
  }
  if (channels_.size() >= 0xffff) return Status::InvalidArgument(path_ + ": too many channels");
  const auto cid = static_cast<uint16_t>(channels_.size());
  NAVSAFE_RETURN_IF_ERROR(
      Emit(Record(Op::kChannel, ChannelContent(cid, schema_id, topic, message_encoding, metadata)),
           true));
  channels_.push_back({cid, schema_id, topic, message_encoding, metadata, 0});
  *id = cid;
  return Status::Ok();
}

Status Writer::AddMetadata(const std::string& name, const KeyValues& metadata) {
  if (!error_.ok()) return error_;
  std::string c;
  Str(&c, name);
  Map(&c, metadata);
  const std::string rec = Record(Op::kMetadata, c);
  const uint64_t at = offset_;
  NAVSAFE_RETURN_IF_ERROR(Emit(rec, true));
  metadata_indexes_.push_back({at, rec.size(), name});
  return Status::Ok();
}

Status Writer::WriteMessage(uint16_t channel_id, uint64_t log_time_ns, uint64_t publish_time_ns,
                            const void* data, size_t size) {
  if (!error_.ok()) return error_;
  if (!file_) return Status::IoError(path_ + ": MCAP file is not open");
  if (channel_id >= channels_.size()) {
    return Status::InvalidArgument(path_ + ": message on unknown channel " +
                                   std::to_string(channel_id));
  }
  ChannelRec& ch = channels_[channel_id];
  // <channel_id u16><sequence u32><log_time u64><publish_time u64><data>
  std::string c;
  c.reserve(22 + size);
  U16(&c, channel_id);
  U32(&c, static_cast<uint32_t>(ch.messages));
  U64(&c, log_time_ns);
  U64(&c, publish_time_ns);
  c.append(static_cast<const char*>(data), size);
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  chunk_ += Record(Op::kMessage, c);
  if (!chunk_has_messages_ || log_time_ns < chunk_start_ns_) chunk_start_ns_ = log_time_ns;
  if (!chunk_has_messages_ || log_time_ns > chunk_end_ns_) chunk_end_ns_ = log_time_ns;
  if (message_count_ == 0 || log_time_ns < start_ns_) start_ns_ = log_time_ns;
  if (message_count_ == 0 || log_time_ns > end_ns_) end_ns_ = log_time_ns;
  chunk_has_messages_ = true;
  ++ch.messages;
  ++message_count_;
  if (chunk_.size() >= options_.chunk_size_bytes) return CloseChunk();
  return Status::Ok();
}

Status Writer::CloseChunk() {
  if (chunk_.empty()) return Status::Ok();
  // Chunk: start, end, uncompressed size and CRC, compression "", records.
  std::string c;
  c.reserve(40 + chunk_.size());
  U64(&c, chunk_start_ns_);
  U64(&c, chunk_end_ns_);
  U64(&c, chunk_.size());
  U32(&c, Crc32(chunk_.data(), chunk_.size()));
  Str(&c, "");
  U64(&c, chunk_.size());
  c.append(chunk_);
  ChunkIndexRec idx;
  idx.start_ns = chunk_start_ns_;
  idx.end_ns = chunk_end_ns_;
  idx.chunk_offset = offset_;
  const std::string chunk_rec = Record(Op::kChunk, c);
  idx.chunk_length = chunk_rec.size();
  idx.records_size = chunk_.size();
  // One Message Index per channel with messages in the chunk, right after it.
  std::string indexes;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string m;
    U16(&m, channel);
    U32(&m, static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      U64(&m, t);
      U64(&m, off);
    }
    idx.index_offsets.emplace_back(channel, offset_ + chunk_rec.size() + indexes.size());
    indexes += Record(Op::kMessageIndex, m);
  }
  idx.index_length = indexes.size();
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
  NAVSAFE_RETURN_IF_ERROR(Emit(chunk_rec, true));
  NAVSAFE_RETURN_IF_ERROR(Emit(indexes, true));
  chunk_indexes_.push_back(std::move(idx));
  return Status::Ok();
}

Status Writer::Flush() {
  if (!error_.ok()) return error_;
  NAVSAFE_RETURN_IF_ERROR(CloseChunk());
  errno = 0;
  if (std::fflush(file_) != 0) return Fail("MCAP write failed at flush (disk full?)");
  return Status::Ok();
}

Status Writer::WriteSummaryAndFooter() {
  // Data End closes the data section with the CRC of everything before it.
  std::string de;
  U32(&de, data_crc_);
  NAVSAFE_RETURN_IF_ERROR(Emit(Record(Op::kDataEnd, de), false));

  // The summary, grouped by opcode; a Summary Offset per group.
  const uint64_t summary_start = offset_;
  std::string summary;
  std::vector<std::pair<Op, std::pair<uint64_t, uint64_t>>> groups;
  auto group = [&](Op op, const std::vector<std::string>& recs) {
    if (recs.empty()) return;
    const uint64_t start = summary_start + summary.size();
    for (const auto& r : recs) summary += r;
    groups.push_back({op, {start, summary_start + summary.size() - start}});
  };
  std::vector<std::string> recs;
  for (const auto& s : schemas_) {
    recs.push_back(Record(Op::kSchema, SchemaContent(s.id, s.name, s.encoding, s.data)));
  }
  group(Op::kSchema, recs);
  recs.clear();
  for (const auto& ch : channels_) {
    recs.push_back(Record(Op::kChannel,
                          ChannelContent(ch.id, ch.schema_id, ch.topic, ch.encoding, ch.metadata)));
  }
  group(Op::kChannel, recs);
  recs.clear();
  for (const auto& ci : chunk_indexes_) {
    std::string c;
    U64(&c, ci.start_ns);
    U64(&c, ci.end_ns);
    U64(&c, ci.chunk_offset);
    U64(&c, ci.chunk_length);
    std::string offsets;
    for (const auto& [channel, off] : ci.index_offsets) {
      U16(&offsets, channel);
      U64(&offsets, off);
    }
    Str(&c, offsets);
    U64(&c, ci.index_length);
    Str(&c, "");
    U64(&c, ci.records_size);  // compressed size: uncompressed chunks
    U64(&c, ci.records_size);
    recs.push_back(Record(Op::kChunkIndex, c));
  }
  group(Op::kChunkIndex, recs);
  recs.clear();
  for (const auto& mi : metadata_indexes_) {
    std::string c;
    U64(&c, mi.offset);
    U64(&c, mi.length);
    Str(&c, mi.name);
    recs.push_back(Record(Op::kMetadataIndex, c));
  }
  group(Op::kMetadataIndex, recs);
  {
    std::string c;
    U64(&c, message_count_);
    U16(&c, static_cast<uint16_t>(schemas_.size()));
    U32(&c, static_cast<uint32_t>(channels_.size()));
    U32(&c, 0);  // attachments
    U32(&c, static_cast<uint32_t>(metadata_indexes_.size()));
    U32(&c, static_cast<uint32_t>(chunk_indexes_.size()));
    U64(&c, message_count_ ? start_ns_ : 0);
    U64(&c, message_count_ ? end_ns_ : 0);
    std::string counts;
    for (const auto& ch : channels_) {
      U16(&counts, ch.id);
      U64(&counts, ch.messages);
    }
    Str(&c, counts);
    group(Op::kStatistics, {Record(Op::kStatistics, c)});
  }
  const uint64_t summary_offset_start = summary_start + summary.size();
  std::string offsets;
  for (const auto& [op, span] : groups) {
    std::string c;
    U8(&c, static_cast<uint8_t>(op));
    U64(&c, span.first);
    U64(&c, span.second);
    offsets += Record(Op::kSummaryOffset, c);
  }
  // Footer: the summary CRC covers the summary, the offsets and the footer
  // up to its own CRC field.
  std::string footer;
  U8(&footer, static_cast<uint8_t>(Op::kFooter));
  U64(&footer, 20);
  U64(&footer, summary_start);
  U64(&footer, summary_offset_start);
  uint32_t crc = Crc32(summary.data(), summary.size());
  crc = Crc32(offsets.data(), offsets.size(), crc);
  crc = Crc32(footer.data(), footer.size(), crc);
  U32(&footer, crc);
  return Emit(summary + offsets + footer + std::string(kMagic, sizeof(kMagic)), false);
}

Status Writer::Close() {
  if (closed_ || !file_) return error_;
  closed_ = true;
  Status st = error_;
  if (st.ok()) st = CloseChunk();
  if (st.ok()) st = WriteSummaryAndFooter();
  errno = 0;
  if (st.ok() && std::fflush(file_) != 0) st = Fail("MCAP write failed at flush (disk full?)");
  if (st.ok() && !direct_ && ::fsync(fileno(file_)) != 0) st = Fail("fsync failed");
  errno = 0;
  const bool close_ok = std::fclose(file_) == 0;
  file_ = nullptr;
  if (st.ok() && !close_ok) st = Fail("MCAP write failed at close (disk full?)");
  if (!st.ok()) {
    if (!direct_) {
      error_ = Status::IoError(st.message() + "; the unfinished recording stays in " +
                               partial_path() + " (readable from the start: `mcap recover`)");
    }
    return error_;
  }
  if (direct_) return Status::Ok();
  errno = 0;
  if (std::rename(partial_path().c_str(), path_.c_str()) != 0) {
    error_ = Status::IoError(partial_path() + ": cannot rename to " + path_ + ": " +
                             std::strerror(errno));
    return error_;
  }
  // The rename itself survives a crash once the folder is synced.
  const size_t slash = path_.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : path_.substr(0, slash + 1);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return Status::Ok();
}

namespace {

// Little-endian reads from a record's content; ok() false once past its end.
struct Bytes {
  const char* p;
  size_t n;
  size_t at = 0;
  bool ok = true;
  uint64_t Int(int w) {
    if (at + w > n) {
      ok = false;
      return 0;
    }
    uint64_t v = 0;
    for (int i = 0; i < w; ++i) v |= uint64_t(uint8_t(p[at + i])) << (8 * i);
    at += w;
    return v;
  }
  std::string Str() {
    const uint64_t len = Int(4);
    if (!ok || at + len > n) {
      ok = false;
      return "";
    }
    std::string s(p + at, len);
    at += len;
    return s;
  }
};

struct McapReadState {
  std::map<uint16_t, std::pair<std::string, std::string>> schemas;  // id -> name, encoding
  std::map<uint16_t, ChannelInfo> channels;
};

// One record's content (op, bytes) of a data section or a chunk.
Status HandleRecord(const std::string& where, uint8_t op, const char* p, size_t n,
                    McapReadState* st, const MessageFn& fn) {
  Bytes b{p, n};
  if (op == uint8_t(Op::kSchema)) {
    const auto id = uint16_t(b.Int(2));
    std::string name = b.Str(), enc = b.Str();
    if (!b.ok) return Status::Corrupt(where + ": a truncated Schema record");
    st->schemas[id] = {name, enc};
  } else if (op == uint8_t(Op::kChannel)) {
    ChannelInfo c;
    c.id = uint16_t(b.Int(2));
    const auto schema = uint16_t(b.Int(2));
    c.topic = b.Str();
    c.message_encoding = b.Str();
    if (!b.ok) return Status::Corrupt(where + ": a truncated Channel record");
    if (schema != 0) {
      const auto it = st->schemas.find(schema);
      if (it == st->schemas.end()) {
        return Status::Corrupt(where + ": channel " + c.topic + " names unknown schema " +
                               std::to_string(schema));
      }
      c.schema_name = it->second.first;
      c.schema_encoding = it->second.second;
    }
    st->channels[c.id] = c;
  } else if (op == uint8_t(Op::kMessage)) {
    MessageView m;
    m.channel_id = uint16_t(b.Int(2));
    m.sequence = uint32_t(b.Int(4));
    m.log_time_ns = b.Int(8);
    m.publish_time_ns = b.Int(8);
    if (!b.ok) return Status::Corrupt(where + ": a truncated Message record");
    const auto it = st->channels.find(m.channel_id);
    if (it == st->channels.end()) {
      return Status::Corrupt(where + ": a message on unknown channel " +
                             std::to_string(m.channel_id));
    }
    m.data = p + b.at;
    m.size = n - b.at;
    return fn(it->second, m);
  }
  return Status::Ok();  // other records carry nothing a message reader needs
}

}  // namespace

bool IsMcapFile(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  char head[sizeof(kMagic)];
  const bool yes = std::fread(head, 1, sizeof(head), f) == sizeof(head) &&
                   std::memcmp(head, kMagic, sizeof(kMagic)) == 0;
  std::fclose(f);
  return yes;
}

Status ReadMessages(const std::string& path, const MessageFn& fn, bool* truncated) {
  if (truncated) *truncated = false;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Status::NotFound(path + ": cannot open MCAP file");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> closer(f, std::fclose);
  char magic[sizeof(kMagic)];
  if (std::fread(magic, 1, sizeof(magic), f) != sizeof(magic) ||
      std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    return Status::Corrupt(path + ": not an MCAP file (bad magic)");
  }
  struct stat sb;
  if (::fstat(fileno(f), &sb) != 0) return Status::IoError(path + ": cannot stat MCAP file");
  const auto file_size = static_cast<uint64_t>(sb.st_size);
  McapReadState st;
  std::string buf;
  uint64_t offset = sizeof(kMagic);
  while (true) {
    unsigned char head[9];
    const size_t got = std::fread(head, 1, sizeof(head), f);
    if (got < sizeof(head)) {
      if (truncated) *truncated = true;  // no Data End: cut short
      return Status::Ok();
    }
    const uint8_t op = head[0];
    uint64_t len = 0;
    for (int i = 0; i < 8; ++i) len |= uint64_t(head[1 + i]) << (8 * i);
    const std::string where = path + ": record at byte " + std::to_string(offset);
    if (op == uint8_t(Op::kDataEnd) || op == uint8_t(Op::kFooter)) return Status::Ok();
    // A record longer than what is left of the file is a cut file (never
    // allocate what a damaged length asks for).
    if (len > file_size - std::min(file_size, offset + sizeof(head))) {
      if (truncated) *truncated = true;
      return Status::Ok();
    }
    buf.resize(len);
    if (std::fread(&buf[0], 1, len, f) != len) {
      if (truncated) *truncated = true;
      return Status::Ok();
    }
    offset += sizeof(head) + len;
    if (op != uint8_t(Op::kChunk)) {
      NAVSAFE_RETURN_IF_ERROR(HandleRecord(where, op, buf.data(), buf.size(), &st, fn));
      continue;
    }
    // A chunk: its header, then its records (uncompressed only).
    Bytes c{buf.data(), buf.size()};
    c.Int(8);
    c.Int(8);
    const uint64_t size = c.Int(8);
    const auto crc = uint32_t(c.Int(4));
    const std::string compression = c.Str();
    const uint64_t records = c.Int(8);
    if (!c.ok || records > buf.size() - c.at) return Status::Corrupt(where + ": a truncated chunk");
    if (!compression.empty()) {
      return Status::InvalidArgument(where + ": a " + compression +
                                     "-compressed chunk (only uncompressed chunks are read)");
    }
    const char* r = buf.data() + c.at;
    if (records != size) return Status::Corrupt(where + ": chunk sizes disagree");
    if (crc != 0 && Crc32(r, records) != crc)
      return Status::Corrupt(where + ": chunk CRC mismatch");
    for (uint64_t at = 0; at < records;) {
      if (records - at < 9) return Status::Corrupt(where + ": a truncated record in the chunk");
      Bytes h{r + at, 9};
      const auto iop = uint8_t(h.Int(1));
      const uint64_t ilen = h.Int(8);
      if (ilen > records - at - 9)
        return Status::Corrupt(where + ": a record longer than its chunk");
      NAVSAFE_RETURN_IF_ERROR(HandleRecord(where, iop, r + at + 9, ilen, &st, fn));
      at += 9 + ilen;
    }
  }
}

}  // namespace mcap
}  // namespace navsafe
