// A participant that speaks the protocol by hand (tests of the DDS
// service): writers of actions and controls, readers of observations and
// control replies in a server's data partition, and a listener that counts
// matches per remote participant.
#pragma once

#include <map>
#include <mutex>
#include <string>
#include <thread>

#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "navsafe/idl/dds_setup.h"
#include "navsafe/msg/protocolPubSubTypes.h"
#include "test_support.h"

namespace navsafe {
namespace testing {

namespace fdds = eprosima::fastdds::dds;

class MatchCount : public fdds::DataWriterListener, public fdds::DataReaderListener {
 public:
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    std::lock_guard<std::mutex> l(mu_);
    n_[dds::PrefixOf(s.last_subscription_handle)] += s.current_count_change;
  }
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& s) override {
    std::lock_guard<std::mutex> l(mu_);
    n_[dds::PrefixOf(s.last_publication_handle)] += s.current_count_change;
  }
  int Of(const dds::GuidPrefix& p) {
    std::lock_guard<std::mutex> l(mu_);
    return n_[p];
  }

 private:
  std::mutex mu_;
  std::map<dds::GuidPrefix, int> n_;
};

// A participant that speaks the protocol by hand.
struct RawPeer {
  ~RawPeer() { dds::DeleteParticipant(p); }
  Status Init(const TestDds& t, const msg::ServerStatus& s) {
    server = s.server_id().c_str();
    for (size_t i = 0; i < prefix.size(); ++i) prefix[i] = s.participant_guid_prefix()[i];
    dds::DdsOptions o;
    o.domain_id = t.domain;
    o.partition = t.partition;
    o.transport = dds::Transport::kLoopback;
    NAVSAFE_RETURN_IF_ERROR(dds::CreateParticipant(o, nullptr, fdds::StatusMask::none(), &p));
    fdds::Topic *t_act, *t_ctrl, *t_obs, *t_reply;
    NAVSAFE_RETURN_IF_ERROR(dds::GetTopicOf<msg::ActionPubSubType>(p, dds::kTopicAction, &t_act));
    NAVSAFE_RETURN_IF_ERROR(
        dds::GetTopicOf<msg::ControlPubSubType>(p, dds::kTopicControl, &t_ctrl));
    NAVSAFE_RETURN_IF_ERROR(
        dds::GetTopicOf<msg::ObservationPubSubType>(p, dds::kTopicObservation, &t_obs));
    NAVSAFE_RETURN_IF_ERROR(
        dds::GetTopicOf<msg::ControlReplyPubSubType>(p, dds::kTopicControlReply, &t_reply));
    const std::string part = s.data_partition().c_str();
    NAVSAFE_RETURN_IF_ERROR(dds::CreatePublisher(p, part, &pub));
    NAVSAFE_RETURN_IF_ERROR(dds::CreateSubscriber(p, part, &sub));
    const auto wm = fdds::StatusMask::publication_matched();
    const auto rm = fdds::StatusMask::subscription_matched();
    NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(pub, t_act, dds::kQosActionWriter, &m, wm, &act_w));
    NAVSAFE_RETURN_IF_ERROR(
        dds::CreateWriter(pub, t_ctrl, dds::kQosControlWriter, &m, wm, &ctrl_w));
    NAVSAFE_RETURN_IF_ERROR(
        dds::CreateReader(sub, t_obs, dds::kQosObservationReader, &m, rm, &obs_r));
    NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(sub, t_reply, dds::kQosControlReplyReader, nullptr,
                                              fdds::StatusMask::none(), &reply_r));
    // Writers and the observation reader matched with the server (3 each).
    if (!Eventually(10.0, [&] { return m.Of(prefix) >= 3; })) {
      return Status::Unavailable("raw peer did not match the server");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // reply reader too
    return Status::Ok();
  }
  Status Control(msg::Control c, msg::ControlReply* reply, double timeout_s = 5.0) {
    c.server_id(server);
    c.client_id(client_id);
    c.request_id(++request);
    ctrl_w->write(&c);
    const bool ok = Eventually(timeout_s, [&] {
      fdds::SampleInfo info;
      msg::ControlReply r;
      while (reply_r->take_next_sample(&r, &info) ==
             eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (info.valid_data && r.request_id() == c.request_id() &&
            r.client_id() == client_id.c_str()) {
          *reply = r;
          return true;
        }
      }
      return false;
    });
    return ok ? Status::Ok() : Status::Unavailable("no reply");
  }
  // Waits for an observation of `env` at `step` (episode `ep`).
  bool WaitObs(uint32_t env, uint64_t ep, uint32_t step, msg::Observation* out) {
    return Eventually(5.0, [&] {
      fdds::SampleInfo info;
      msg::Observation o;
      bool got = false;
      while (obs_r->take_next_sample(&o, &info) ==
             eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (info.valid_data && o.env_id() == env && o.header().step() == step &&
            (ep == ~0ull || o.header().episode_id() == ep)) {
          *out = o;
          got = true;
        }
      }
      return got;
    });
  }
  void Act(uint32_t env, uint64_t ep, uint32_t step, double v, double w,
           const std::string& sid = "") {
    msg::Action a;
    a.server_id(sid.empty() ? server : sid);
    a.env_id(env);
    a.episode_id(ep);
    a.step(step);
    a.v_mps(v);
    a.w_radps(w);
    act_w->write(&a);
  }
  std::string server;
  std::string client_id = "raw-peer";
  dds::GuidPrefix prefix{};
  fdds::DomainParticipant* p = nullptr;
  fdds::Publisher* pub = nullptr;
  fdds::Subscriber* sub = nullptr;
  fdds::DataWriter *act_w = nullptr, *ctrl_w = nullptr;
  fdds::DataReader *obs_r = nullptr, *reply_r = nullptr;
  MatchCount m;
  uint64_t request = 0;
};

}  // namespace testing
}  // namespace navsafe
