// Decoding hostile samples (issue 28, found by tests/fuzz/samples_fuzz):
// a ServerStatus whose class_names sequence claims 100 million entries
// made fastddsgen's code resize the vector before reading a single entry
// (3.2 GB for one sample, in every process that reads server status). The
// generated code is patched at build time (idl/bound_sequences.cmake): the
// sample is rejected and counted, with no large allocation.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cstring>

#include "navsafe/idl/safe_type.h"
#include "navsafe/msg/protocolPubSubTypes.h"

namespace navsafe {
namespace {

TEST(WireDecodeTest, AHugeSequenceLengthIsRejectedWithoutAllocatingIt) {
  msg::ServerStatus s;
  s.server_id("srv");
  s.class_names().push_back("QQQQQQQQ");
  dds::SafeType<msg::ServerStatusPubSubType> type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload{type.getSerializedSizeProvider(&s)()};
  ASSERT_TRUE(type.serialize(&s, &payload));
  // The class name's bytes; its length is the 4 bytes before, the
  // sequence's length the 4 before those.
  const std::string bytes(reinterpret_cast<const char*>(payload.data), payload.length);
  const size_t at = bytes.find("QQQQQQQQ");
  ASSERT_NE(at, std::string::npos);
  ASSERT_GE(at, 8u);
  uint32_t n = 0;
  std::memcpy(&n, payload.data + at - 8, 4);
  ASSERT_EQ(n, 1u);
  const uint32_t huge = 100000000;
  std::memcpy(payload.data + at - 8, &huge, 4);

  struct rusage before {};
  ::getrusage(RUSAGE_SELF, &before);
  const uint64_t malformed = dds::MalformedSampleCounter().load();
  msg::ServerStatus out;
  EXPECT_FALSE(type.deserialize(&payload, &out));
  EXPECT_EQ(dds::MalformedSampleCounter().load(), malformed + 1);
  struct rusage after {};
  ::getrusage(RUSAGE_SELF, &after);
  EXPECT_LT(after.ru_maxrss - before.ru_maxrss, 256 * 1024)
      << "peak RSS grew by " << (after.ru_maxrss - before.ru_maxrss) / 1024 << " MiB";

  // The untouched sample still decodes.
  std::memcpy(payload.data + at - 8, &n, 4);
  EXPECT_TRUE(type.deserialize(&payload, &out));
  ASSERT_EQ(out.class_names().size(), 1u);
  EXPECT_EQ(std::string(out.class_names()[0].c_str()), "QQQQQQQQ");
}

}  // namespace
}  // namespace navsafe
