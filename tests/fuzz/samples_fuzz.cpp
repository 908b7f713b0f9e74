// libFuzzer: the server's decode of Action, ActionBatch, Control and
// ServerStatus samples (the SafeType deserialisers every reader uses) from
// arbitrary payload bytes. The first byte picks the type; the rest is the
// serialised payload (encapsulation header included).
#include <cstring>

#include "navsafe/idl/safe_type.h"
#include "navsafe/msg/protocolPubSubTypes.h"

namespace {

template <class T, class Data>
void Decode(const uint8_t* data, size_t size) {
  navsafe::dds::SafeType<T> type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload{static_cast<uint32_t>(size)};
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = uint32_t(size);
  Data d;
  (void)type.deserialize(&payload, &d);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  namespace msg = navsafe::msg;
  switch (data[0] % 4) {
    case 0:
      Decode<msg::ActionPubSubType, msg::Action>(data + 1, size - 1);
      break;
    case 1:
      Decode<msg::ActionBatchPubSubType, msg::ActionBatch>(data + 1, size - 1);
      break;
    case 2:
      Decode<msg::ControlPubSubType, msg::Control>(data + 1, size - 1);
      break;
    default:
      Decode<msg::ServerStatusPubSubType, msg::ServerStatus>(data + 1, size - 1);
      break;
  }
  return 0;
}
