// SafeType<PubSubType>: a generated TopicDataType whose deserialize() never
// throws. Fast CDR throws for bad bytes (e.g. a bool that is not 0/1) and the
// generated code only catches NotEnoughMemoryException, so a malformed sample
// from any participant would terminate the reader's process. Here every
// exception becomes a rejected sample, counted process-wide. Same type name,
// so it matches the plain generated type on the wire. Thread-safe.
#pragma once

#include <atomic>
#include <cstdint>

#include <fastcdr/exceptions/Exception.h>
#include <fastdds/rtps/common/SerializedPayload.h>

namespace navsafe {
namespace dds {

// Samples of any SafeType that failed to deserialize in this process.
std::atomic<uint64_t>& MalformedSampleCounter();

template <class Base>
class SafeType : public Base {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      if (Base::deserialize(payload, data)) return true;
    } catch (const eprosima::fastcdr::exception::Exception&) {
    } catch (const std::exception&) {
    }
    MalformedSampleCounter().fetch_add(1, std::memory_order_relaxed);
    return false;
  }
};

}  // namespace dds
}  // namespace navsafe
