// The MCAP writer (navsafe/common/mcap.h) against the format: the CRC, the
// byte layout of every record it writes (walked here by a reader written
// from the spec, independent of the writer), the indexes pointing where they
// say, the atomic finish and the errors. The official reader's view of a
// whole episode recording is tests/tools/mcap_reader (ctest mcap_reader_*).
#include "navsafe/common/mcap.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace navsafe::mcap {
namespace {

std::string TempPath(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string(::testing::TempDir()) + "navsafe_mcap_" + std::to_string(::getpid()) + "_" +
         info->name() + "_" + name;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A bounds-checked little-endian cursor over a byte string.
struct Cursor {
  const std::string& b;
  size_t at;
  size_t end;
  bool ok = true;
  Cursor(const std::string& bytes, size_t start, size_t stop) : b(bytes), at(start), end(stop) {}
  uint64_t Int(int n) {
    if (at + n > end) {
      ok = false;
      return 0;
    }
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= uint64_t(uint8_t(b[at + i])) << (8 * i);
    at += n;
    return v;
  }
  std::string Bytes(uint64_t n) {
    if (at + n > end) {
      ok = false;
      return "";
    }
    std::string s = b.substr(at, n);
    at += n;
    return s;
  }
  std::string Str() { return Bytes(Int(4)); }
};

struct Rec {
  uint8_t op;
  size_t offset;   // of the opcode
  size_t content;  // offset of the content
  uint64_t length;
};

// The records of b[start, stop).
std::vector<Rec> Records(const std::string& b, size_t start, size_t stop) {
  std::vector<Rec> out;
  Cursor c(b, start, stop);
  while (c.ok && c.at < stop) {
    Rec r;
    r.offset = c.at;
    r.op = uint8_t(c.Int(1));
    r.length = c.Int(8);
    r.content = c.at;
    if (!c.ok || r.content + r.length > stop) {
      ADD_FAILURE() << "record at " << r.offset << " runs past " << stop;
      break;
    }
    out.push_back(r);
    c.at += r.length;
  }
  return out;
}

TEST(McapCrc, MatchesTheCheckValueOfCrc32IsoHdlc) {
  const char* s = "123456789";
  EXPECT_EQ(Crc32(s, 9), 0xCBF43926u);
  // Continued in pieces == in one go.
  EXPECT_EQ(Crc32(s + 4, 5, Crc32(s, 4)), 0xCBF43926u);
  EXPECT_EQ(Crc32(s, 0), 0u);
}

TEST(McapWriter, EmptyFileIsMagicHeaderDataEndSummaryFooterMagic) {
  const std::string path = TempPath("empty.mcap");
  Writer w;
  WriterOptions o;
  o.profile = "x-test";
  o.library = "navsafe-test";
  ASSERT_TRUE(w.Open(path, o).ok());
  ASSERT_TRUE(w.Close().ok());
  const std::string b = ReadAll(path);
  ASSERT_GE(b.size(), 16u);
  EXPECT_EQ(b.substr(0, 8), std::string(kMagic, 8));
  EXPECT_EQ(b.substr(b.size() - 8), std::string(kMagic, 8));
  const auto recs = Records(b, 8, b.size() - 8);
  ASSERT_GE(recs.size(), 3u);
  EXPECT_EQ(recs.front().op, uint8_t(Op::kHeader));
  Cursor h(b, recs.front().content, recs.front().content + recs.front().length);
  EXPECT_EQ(h.Str(), "x-test");
  EXPECT_EQ(h.Str(), "navsafe-test");
  EXPECT_EQ(recs[1].op, uint8_t(Op::kDataEnd));
  EXPECT_EQ(recs.back().op, uint8_t(Op::kFooter));
  EXPECT_EQ(recs.back().length, 20u);
}

// Writes two schemas, three channels (one without schema), a metadata
// record and `n` messages spread over several chunks.
void WriteSample(const std::string& path, int n, uint64_t chunk_bytes) {
  Writer w;
  WriterOptions o;
  o.chunk_size_bytes = chunk_bytes;
  ASSERT_TRUE(w.Open(path, o).ok());
  uint16_t s1 = 0, s2 = 0, c0 = 0, c1 = 0, c2 = 0;
  ASSERT_TRUE(w.AddSchema("pkg/msg/A", "ros2msg", "float32 x\n", &s1).ok());
  ASSERT_TRUE(w.AddSchema("B", "jsonschema", "{\"type\":\"object\"}", &s2).ok());
  EXPECT_EQ(s1, 1);
  EXPECT_EQ(s2, 2);
  ASSERT_TRUE(w.AddChannel(s1, "/a", "cdr", {{"offered_qos_profiles", ""}}, &c0).ok());
  ASSERT_TRUE(w.AddChannel(s2, "/b", "json", {}, &c1).ok());
  ASSERT_TRUE(w.AddChannel(0, "/raw", "x-bytes", {}, &c2).ok());
  EXPECT_EQ(c0, 0);
  EXPECT_EQ(c2, 2);
  ASSERT_TRUE(w.AddMetadata("navsafe", {{"profile", "table1"}, {"seed", "1"}}).ok());
  for (int i = 0; i < n; ++i) {
    const std::string payload = "message " + std::to_string(i);
    const uint16_t ch = i % 3 == 0 ? c0 : i % 3 == 1 ? c1 : c2;
    ASSERT_TRUE(
        w.WriteMessage(ch, 1000 + 10 * i, 1000 + 10 * i, payload.data(), payload.size()).ok());
    if (i == n / 2) {
      ASSERT_TRUE(w.Flush().ok());
    }
  }
  EXPECT_EQ(w.message_count(), uint64_t(n));
  ASSERT_TRUE(w.Close().ok());
}

TEST(McapWriter, EveryRecordIndexAndCrcIsWhereTheSpecPutsIt) {
  const std::string path = TempPath("layout.mcap");
  const int n = 40;
  WriteSample(path, n, 200);
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  const std::string b = ReadAll(path);
  ASSERT_EQ(b.substr(0, 8), std::string(kMagic, 8));
  ASSERT_EQ(b.substr(b.size() - 8), std::string(kMagic, 8));

  // Footer: fixed 29 bytes before the trailing magic.
  const size_t footer_at = b.size() - 8 - 29;
  Cursor f(b, footer_at, b.size() - 8);
  ASSERT_EQ(f.Int(1), uint64_t(Op::kFooter));
  ASSERT_EQ(f.Int(8), 20u);
  const uint64_t summary_start = f.Int(8);
  const uint64_t summary_offset_start = f.Int(8);
  const uint32_t summary_crc = uint32_t(f.Int(4));
  ASSERT_GT(summary_start, 0u);
  ASSERT_GT(summary_offset_start, summary_start);
  EXPECT_EQ(summary_crc, Crc32(b.data() + summary_start, footer_at + 1 + 8 + 16 - summary_start));

  // Data section: header first, Data End last, with the CRC of every byte
  // before it (magic and header included, as the official writers do).
  const auto data = Records(b, 8, summary_start);
  ASSERT_GE(data.size(), 3u);
  EXPECT_EQ(data.front().op, uint8_t(Op::kHeader));
  const Rec& de = data.back();
  ASSERT_EQ(de.op, uint8_t(Op::kDataEnd));
  EXPECT_EQ(Cursor(b, de.content, de.content + 4).Int(4), Crc32(b.data(), de.offset));

  // Chunks: CRC of the records, messages inside, a Message Index per
  // channel right after each chunk whose entries point at those messages.
  std::map<size_t, Rec> chunks;
  std::map<size_t, Rec> by_offset;
  int messages_in_chunks = 0;
  std::map<uint16_t, uint64_t> per_channel;
  for (const auto& r : data) {
    by_offset[r.offset] = r;
    EXPECT_NE(r.op, uint8_t(Op::kMessage)) << "a message outside a chunk at " << r.offset;
    if (r.op != uint8_t(Op::kChunk)) continue;
    chunks[r.offset] = r;
    Cursor c(b, r.content, r.content + r.length);
    const uint64_t start_ns = c.Int(8), end_ns = c.Int(8), size = c.Int(8);
    const uint32_t crc = uint32_t(c.Int(4));
    EXPECT_EQ(c.Str(), "");  // uncompressed
    ASSERT_EQ(c.Int(8), size);
    const size_t recs_at = c.at;
    EXPECT_EQ(crc, Crc32(b.data() + recs_at, size));
    uint64_t lo = ~0ull, hi = 0;
    for (const auto& m : Records(b, recs_at, recs_at + size)) {
      ASSERT_EQ(m.op, uint8_t(Op::kMessage));
      Cursor mc(b, m.content, m.content + m.length);
      const uint16_t ch = uint16_t(mc.Int(2));
      EXPECT_EQ(mc.Int(4), per_channel[ch]++);  // sequence per channel
      const uint64_t t = mc.Int(8);
      EXPECT_EQ(mc.Int(8), t);
      lo = std::min(lo, t);
      hi = std::max(hi, t);
      ++messages_in_chunks;
    }
    EXPECT_EQ(start_ns, lo);
    EXPECT_EQ(end_ns, hi);
  }
  EXPECT_EQ(messages_in_chunks, n);
  EXPECT_GT(chunks.size(), 2u);  // 200-byte chunks and a Flush()

  // Summary: groups by opcode, each pointed at by a Summary Offset.
  const auto summary = Records(b, summary_start, summary_offset_start);
  const auto offsets = Records(b, summary_offset_start, footer_at);
  std::map<uint8_t, int> group_count;
  for (const auto& so : offsets) {
    ASSERT_EQ(so.op, uint8_t(Op::kSummaryOffset));
    Cursor c(b, so.content, so.content + so.length);
    const uint8_t op = uint8_t(c.Int(1));
    const uint64_t start = c.Int(8), len = c.Int(8);
    const auto group = Records(b, start, start + len);
    ASSERT_FALSE(group.empty());
    for (const auto& g : group) EXPECT_EQ(g.op, op);
    group_count[op] = int(group.size());
  }
  EXPECT_EQ(group_count[uint8_t(Op::kSchema)], 2);
  EXPECT_EQ(group_count[uint8_t(Op::kChannel)], 3);
  EXPECT_EQ(group_count[uint8_t(Op::kChunkIndex)], int(chunks.size()));
  EXPECT_EQ(group_count[uint8_t(Op::kMetadataIndex)], 1);
  EXPECT_EQ(group_count[uint8_t(Op::kStatistics)], 1);

  int indexed = 0;
  for (const auto& r : summary) {
    Cursor c(b, r.content, r.content + r.length);
    if (r.op == uint8_t(Op::kChunkIndex)) {
      c.Int(8);
      c.Int(8);
      const uint64_t at = c.Int(8), len = c.Int(8);
      ASSERT_TRUE(chunks.count(at)) << "chunk index points at " << at;
      EXPECT_EQ(len, 9 + chunks[at].length);
      const uint64_t map_len = c.Int(4);
      const size_t map_end = c.at + map_len;
      while (c.at < map_end) {
        const uint16_t ch = uint16_t(c.Int(2));
        const uint64_t mi_at = c.Int(8);
        ASSERT_TRUE(by_offset.count(mi_at));
        const Rec& mi = by_offset[mi_at];
        ASSERT_EQ(mi.op, uint8_t(Op::kMessageIndex));
        Cursor m(b, mi.content, mi.content + mi.length);
        EXPECT_EQ(m.Int(2), ch);
        const uint64_t entries_len = m.Int(4);
        // Each entry: (log_time, offset into the chunk's records).
        const Rec& chunk = chunks[at];
        const size_t recs_at = chunk.content + 8 + 8 + 8 + 4 + 4 + 8;
        for (uint64_t e = 0; e < entries_len / 16; ++e) {
          const uint64_t t = m.Int(8), off = m.Int(8);
          Cursor msg(b, recs_at + off, chunk.content + chunk.length);
          ASSERT_EQ(msg.Int(1), uint64_t(Op::kMessage));
          msg.Int(8);
          EXPECT_EQ(msg.Int(2), ch);
          msg.Int(4);
          EXPECT_EQ(msg.Int(8), t);
          ++indexed;
        }
      }
      EXPECT_EQ(
          c.Int(8), 0u + [&] {
            uint64_t total = 0;
            for (size_t o = at + 9 + chunks[at].length;
                 by_offset.count(o) && by_offset[o].op == uint8_t(Op::kMessageIndex);
                 o += 9 + by_offset[o].length)
              total += 9 + by_offset[o].length;
            return total;
          }());
      EXPECT_EQ(c.Str(), "");
    } else if (r.op == uint8_t(Op::kStatistics)) {
      EXPECT_EQ(c.Int(8), uint64_t(n));
      EXPECT_EQ(c.Int(2), 2u);  // schemas
      EXPECT_EQ(c.Int(4), 3u);  // channels
      EXPECT_EQ(c.Int(4), 0u);  // attachments
      EXPECT_EQ(c.Int(4), 1u);  // metadata
      EXPECT_EQ(c.Int(4), chunks.size());
      EXPECT_EQ(c.Int(8), 1000u);
      EXPECT_EQ(c.Int(8), 1000u + 10 * (n - 1));
      const uint64_t map_len = c.Int(4);
      EXPECT_EQ(map_len, 3u * 10);
      uint64_t total = 0;
      for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(c.Int(2), uint64_t(i));
        total += c.Int(8);
      }
      EXPECT_EQ(total, uint64_t(n));
    } else if (r.op == uint8_t(Op::kMetadataIndex)) {
      const uint64_t at = c.Int(8), len = c.Int(8);
      ASSERT_TRUE(by_offset.count(at));
      EXPECT_EQ(by_offset[at].op, uint8_t(Op::kMetadata));
      EXPECT_EQ(len, 9 + by_offset[at].length);
      EXPECT_EQ(c.Str(), "navsafe");
    } else if (r.op == uint8_t(Op::kChannel)) {
      const uint16_t id = uint16_t(c.Int(2));
      c.Int(2);
      const std::string topic = c.Str();
      EXPECT_EQ(topic, id == 0 ? "/a" : id == 1 ? "/b" : "/raw");
    }
    EXPECT_TRUE(c.ok) << "summary record " << int(r.op) << " at " << r.offset;
  }
  EXPECT_EQ(indexed, n);
}

TEST(McapWriter, ASchemaAndChannelRecordEncodeTheirFields) {
  const std::string path = TempPath("fields.mcap");
  Writer w;
  ASSERT_TRUE(w.Open(path).ok());
  uint16_t s = 0, c = 0;
  ASSERT_TRUE(w.AddSchema("sensor_msgs/msg/LaserScan", "ros2msg", "float32 angle_min", &s).ok());
  ASSERT_TRUE(w.AddChannel(s, "/robot_0/scan", "cdr", {{"k", "v"}}, &c).ok());
  ASSERT_TRUE(w.Close().ok());
  const std::string b = ReadAll(path);
  const auto recs = Records(b, 8, b.size() - 8);
  ASSERT_GE(recs.size(), 3u);
  ASSERT_EQ(recs[1].op, uint8_t(Op::kSchema));
  Cursor sc(b, recs[1].content, recs[1].content + recs[1].length);
  EXPECT_EQ(sc.Int(2), 1u);
  EXPECT_EQ(sc.Str(), "sensor_msgs/msg/LaserScan");
  EXPECT_EQ(sc.Str(), "ros2msg");
  EXPECT_EQ(sc.Str(), "float32 angle_min");
  EXPECT_EQ(sc.at, recs[1].content + recs[1].length);
  ASSERT_EQ(recs[2].op, uint8_t(Op::kChannel));
  Cursor ch(b, recs[2].content, recs[2].content + recs[2].length);
  EXPECT_EQ(ch.Int(2), 0u);
  EXPECT_EQ(ch.Int(2), 1u);
  EXPECT_EQ(ch.Str(), "/robot_0/scan");
  EXPECT_EQ(ch.Str(), "cdr");
  EXPECT_EQ(ch.Int(4), 4u + 1 + 4 + 1);
  EXPECT_EQ(ch.Str(), "k");
  EXPECT_EQ(ch.Str(), "v");
  EXPECT_EQ(ch.at, recs[2].content + recs[2].length);
}

TEST(McapWriter, UnknownChannelOrSchemaIsRejected) {
  Writer w;
  ASSERT_TRUE(w.Open(TempPath("bad.mcap")).ok());
  uint16_t id = 0;
  EXPECT_EQ(w.AddChannel(7, "/x", "cdr", {}, &id).code(), Status::kInvalidArgument);
  EXPECT_EQ(w.WriteMessage(3, 0, 0, "x", 1).code(), Status::kInvalidArgument);
  EXPECT_TRUE(w.Close().ok());
}

TEST(McapWriter, ABadPathIsAnErrorNamingItAndLeavesNoFile) {
  const std::string dir = TempPath("no_such_dir");
  Writer w;
  const Status st = w.Open(dir + "/x.mcap");
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Status::kIoError);
  EXPECT_NE(st.message().find(dir + "/x.mcap"), std::string::npos) << st.ToString();
  EXPECT_FALSE(std::filesystem::exists(dir));
  // A folder is not a file.
  Writer w2;
  EXPECT_FALSE(w2.Open(std::string(::testing::TempDir())).ok());
}

TEST(McapWriter, TheFinalPathAppearsOnlyAtASuccessfulClose) {
  const std::string path = TempPath("atomic.mcap");
  std::filesystem::remove(path);
  Writer w;
  ASSERT_TRUE(w.Open(path).ok());
  uint16_t c = 0;
  ASSERT_TRUE(w.AddChannel(0, "/x", "x-bytes", {}, &c).ok());
  ASSERT_TRUE(w.WriteMessage(c, 1, 1, "abc", 3).ok());
  ASSERT_TRUE(w.Flush().ok());
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_GT(std::filesystem::file_size(path + ".partial"), 8u);
  ASSERT_TRUE(w.Close().ok());
  EXPECT_TRUE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  EXPECT_TRUE(w.Close().ok());  // idempotent
}

TEST(McapWriter, AFullDiskIsAStickyErrorAndNoSuccess) {
  // /dev/full: a device, written in place; every flush fails with ENOSPC.
  Writer w;
  WriterOptions o;
  o.chunk_size_bytes = 64;
  ASSERT_TRUE(w.Open("/dev/full", o).ok());
  uint16_t c = 0;
  ASSERT_TRUE(w.AddChannel(0, "/x", "x-bytes", {}, &c).ok());
  const std::string big(1 << 16, 'x');
  Status st;
  for (int i = 0; i < 4 && st.ok(); ++i) st = w.WriteMessage(c, i, i, big.data(), big.size());
  if (st.ok()) st = w.Flush();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Status::kIoError);
  EXPECT_NE(st.message().find("/dev/full"), std::string::npos) << st.ToString();
  EXPECT_NE(st.message().find("write failed"), std::string::npos) << st.ToString();
  // Sticky: later calls and Close() report it.
  EXPECT_FALSE(w.WriteMessage(c, 9, 9, "x", 1).ok());
  EXPECT_FALSE(w.Close().ok());
}

TEST(McapReader, ReadsBackEveryMessageWithItsChannelInOrder) {
  const std::string path = TempPath("read.mcap");
  const int n = 40;
  WriteSample(path, n, 200);
  std::vector<std::string> topics, payloads;
  std::vector<uint64_t> times;
  bool truncated = true;
  ASSERT_TRUE(ReadMessages(
                  path,
                  [&](const ChannelInfo& ch, const MessageView& m) {
                    topics.push_back(ch.topic + "|" + ch.message_encoding + "|" + ch.schema_name);
                    payloads.emplace_back(m.data, m.size);
                    times.push_back(m.log_time_ns);
                    return Status::Ok();
                  },
                  &truncated)
                  .ok());
  EXPECT_FALSE(truncated);
  ASSERT_EQ(payloads.size(), size_t(n));
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(payloads[i], "message " + std::to_string(i));
    EXPECT_EQ(times[i], 1000u + 10 * i);
  }
  EXPECT_EQ(topics[0], "/a|cdr|pkg/msg/A");
  EXPECT_EQ(topics[1], "/b|json|B");
  EXPECT_EQ(topics[2], "/raw|x-bytes|");
  EXPECT_TRUE(IsMcapFile(path));
  // A callback's error stops the read.
  int seen = 0;
  const Status stop = ReadMessages(path, [&](const ChannelInfo&, const MessageView&) {
    return ++seen == 3 ? Status::Internal("enough") : Status::Ok();
  });
  EXPECT_EQ(stop.code(), Status::kInternal);
  EXPECT_EQ(seen, 3);
}

TEST(McapReader, ACutFileReadsItsWholeChunksAndSaysItWasCut) {
  const std::string path = TempPath("cut.mcap");
  WriteSample(path, 40, 200);
  std::string b = ReadAll(path);
  // Cut in the middle: the chunks before the cut are read.
  b.resize(b.size() / 2);
  const std::string cut = path + ".cut";
  std::ofstream(cut, std::ios::binary) << b;
  int n = 0;
  bool truncated = false;
  ASSERT_TRUE(ReadMessages(
                  cut, [&](const ChannelInfo&, const MessageView&) { return ++n, Status::Ok(); },
                  &truncated)
                  .ok());
  EXPECT_TRUE(truncated);
  EXPECT_GT(n, 0);
  EXPECT_LT(n, 40);
}

TEST(McapReader, ADamagedHugeLengthIsACutNotAnAllocation) {
  // Magic, then a Chunk record claiming 2^40 bytes: read as a cut file at
  // once (the reader never allocates what a damaged length asks for).
  std::string b(kMagic, 8);
  b.push_back(char(Op::kChunk));
  for (int i = 0; i < 8; ++i) b.push_back(i == 5 ? char(1) : char(0));
  b += std::string(64, 'x');
  const std::string path = TempPath("huge.mcap");
  std::ofstream(path, std::ios::binary) << b;
  bool truncated = false;
  EXPECT_TRUE(
      ReadMessages(
          path, [](const ChannelInfo&, const MessageView&) { return Status::Ok(); }, &truncated)
          .ok());
  EXPECT_TRUE(truncated);
}

TEST(McapReader, AFlippedByteInAChunkIsCorruptNotOtherData) {
  const std::string path = TempPath("flip.mcap");
  WriteSample(path, 40, 200);
  std::string b = ReadAll(path);
  const auto recs = Records(b, 8, b.size() - 8);
  size_t chunk = 0;
  for (const auto& r : recs) {
    if (r.op == uint8_t(Op::kChunk)) {
      chunk = r.content;
      break;
    }
  }
  ASSERT_GT(chunk, 0u);
  b[chunk + 40 + 30] ^= 0x04;  // inside the first chunk's records
  const std::string bad = path + ".bad";
  std::ofstream(bad, std::ios::binary) << b;
  const Status st =
      ReadMessages(bad, [](const ChannelInfo&, const MessageView&) { return Status::Ok(); });
  EXPECT_EQ(st.code(), Status::kCorrupt);
  EXPECT_NE(st.message().find("CRC"), std::string::npos) << st.ToString();
  EXPECT_EQ(ReadMessages(TempPath("none.mcap"),
                         [](const ChannelInfo&, const MessageView&) { return Status::Ok(); })
                .code(),
            Status::kNotFound);
  std::ofstream(TempPath("text.mcap")) << "not mcap at all";
  EXPECT_EQ(ReadMessages(TempPath("text.mcap"),
                         [](const ChannelInfo&, const MessageView&) { return Status::Ok(); })
                .code(),
            Status::kCorrupt);
}

}  // namespace
}  // namespace navsafe::mcap
