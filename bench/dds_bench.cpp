// navsafe-bench-dds: lockstep over DDS against in-process stepping and a
// bare Fast DDS ping-pong, in one run.
//
// For each case (K envs per server, per-env or batched topics):
//   inproc    K envs of a navsafe::VecEnv stepped in this process, split
//             over the server's thread count (the learner's in-process path);
//   pingpong  a bare ping-pong with a child process: the identical payload
//             (an Observation / ObservationBatch of K rows out, an Action /
//             ActionBatch back), the same QoS profiles and transport, the
//             pong answered in its listener;
//   lockstep  a navsafe-server child process and a navsafe::client here,
//             in blocks alternated with the in-process ones (same rounds).
// Protocol overhead = (lockstep RTT − in-process step − client compute) ÷
// ping-pong RTT, with medians. Prints a table; --json prints one JSON object
// per case instead.
//
// Usage: navsafe-bench-dds [--ks 1,4,16] [--rounds N] [--threads T]
//        [--transport shm_udp|udp|loopback] [--pipeline G] [--no-shm] [--no-pin]
//        [--secure] [--json]
// --secure adds, per K, the lockstep cases over DDS again with DDS Security
// (identities made by navsafe::dds::InitSecurityDir in a temporary
// directory, the server and the client authenticated, payload and
// submessages encrypted); their last column is the secured ÷ unsecured
// lockstep RTT (medians) of the same K and topics, measured in this run.
// --pipeline G adds, for K >= 8, a case with G groups of slots in flight
// (Client::SendActions/AwaitStep on slot subsets). Every K also gets a
// "shm" case: the batches through the server's shared-memory lockstep
// channel instead of DDS (--no-shm: left out); its overhead column uses the
// DDS ping-pong of the same K.
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "navsafe/client/client.h"
#include "navsafe/common/child_process.h"
#include "navsafe/common/cli.h"
#include "navsafe/common/cli_app.h"
#include "navsafe/common/vec_env.h"
#include "navsafe/msg/protocolPubSubTypes.h"
#include "navsafe/server/step_pool.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;
using navsafe::Status;
using Clock = std::chrono::steady_clock;

double NowUs() {
  return std::chrono::duration<double, std::micro>(Clock::now().time_since_epoch()).count();
}

struct Stats {
  double median_us = 0, p99_us = 0, mean_us = 0;
};

Stats Summarise(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.median_us = v[v.size() / 2];
  s.p99_us = v[std::min(v.size() - 1, size_t(double(v.size()) * 0.99))];
  double sum = 0;
  for (double x : v) sum += x;
  s.mean_us = sum / double(v.size());
  return s;
}

struct Options {
  std::vector<int> ks = {1, 4, 16};
  int rounds = 2000;
  int threads = 1;
  std::string transport = "shm_udp";
  bool json = false;
  int pipeline = 1;          // > 1: also a pipelined case with this many groups (K >= 8)
  bool shm = true;           // also the shared-memory channel case per K
  bool pin = true;           // --no-pin: leave placement to the scheduler
  bool secure = false;       // --secure: also the DDS cases with DDS Security
  std::string security_dir;  // made by main() for --secure
  // Pong child.
  bool pong = false;
  int domain = 0;
  std::string partition;
  int k = 1;
  bool batched = true;
  int dim = 0;
};

std::string ModelPath() {
  return std::string(NAVSAFE_SOURCE_DIR) + "/configs/profiles/paper.pbtxt";
}

// CPU placement. On a shared VM each vCPU's speed drifts on its own (here:
// the same env steps took 18 or 25 us for seconds at a time, per vCPU), so a
// server on one vCPU and an in-process baseline on the other compare the
// two vCPUs, not the protocol: ratios from 53 % to 102 % in one hour. With
// one server thread and two CPUs the bench therefore pins the stepping
// side (the server and its pong twin, with their threads, and the
// in-process blocks) to one CPU and the client side (this process's DDS
// threads and the client's polling) to another: the same cores for both.
struct Placement {
  bool on = false;
  int step_cpu = -1, client_cpu = -1;
  cpu_set_t all;
};
Placement g_place;

void PinThisThread(int cpu) {
  if (!g_place.on) return;
  cpu_set_t s;
  CPU_ZERO(&s);
  CPU_SET(cpu, &s);
  sched_setaffinity(0, sizeof(s), &s);
}

void SetUpPlacement(const Options& o) {
  CPU_ZERO(&g_place.all);
  if (sched_getaffinity(0, sizeof(g_place.all), &g_place.all) != 0) return;
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &g_place.all)) cpus.push_back(c);
  if (!o.pin || o.threads != 1 || cpus.size() < 2) return;
  g_place.on = true;
  g_place.step_cpu = cpus[1];
  g_place.client_cpu = cpus[0];
  PinThisThread(g_place.client_cpu);
}

// A child started inside this scope runs on the stepping CPU.
struct OnStepCpu {
  OnStepCpu() { PinThisThread(g_place.step_cpu); }
  ~OnStepCpu() { PinThisThread(g_place.client_cpu); }
};

navsafe::Action PolicyAction(int env, uint32_t step) {
  navsafe::Action a;
  a.v_mps = 0.35 + 0.25 * std::sin(0.05 * double(step) + env);
  a.w_radps = 0.4 * std::cos(0.07 * double(step) + 2.0 * env);
  return a;
}

// ------------------------------------------------------------ in-process --

// K envs of a navsafe::VecEnv, the learner's in-process path, split over the
// same number of threads as the server's pool. The lockstep case runs it in
// blocks alternated with its own (Rounds), so that both see the same
// machine: on a shared VM the speed of either drifts by a third within a
// run, which made ratios of back-to-back measurements swing.
class InProcess {
 public:
  InProcess(const Options& o, int k)
      : k_(k), threads_(std::min(o.threads, k)), pool_(threads_), actions_(size_t(k)) {
    auto model = std::make_shared<navsafe::Model>();
    if (!navsafe::LoadModel(ModelPath(), model.get()).ok()) return;
    navsafe::VecEnvOptions vo;
    vo.num_envs = k;
    vo.base_seed = 11;
    env_ = std::make_unique<navsafe::VecEnv>(model, vo);
    if (!env_->ResetAll().ok()) env_.reset();
  }
  bool ok() const { return env_ != nullptr; }

  // n rounds of K steps; recorded unless warm-up.
  void Rounds(int n, bool record) {
    for (int r = 0; r < n && env_; ++r) {
      for (int i = 0; i < k_; ++i)
        actions_[size_t(i)] = PolicyAction(i, uint32_t(env_->env(i).state().step));
      const double t0 = NowUs();
      pool_.Run(threads_, [&](int part) {
        env_->StepRange(k_ * part / threads_, k_ * (part + 1) / threads_, actions_.data());
      });
      const double dt = NowUs() - t0;
      if (record) {
        t_.push_back(dt);
        total_us_ += dt;
      }
    }
  }
  Stats stats() const { return Summarise(t_); }
  double steps_per_s() const {
    return total_us_ > 0 ? double(k_) * double(t_.size()) / (total_us_ * 1e-6) : 0.0;
  }

 private:
  int k_, threads_;
  navsafe::server::StepPool pool_;
  std::unique_ptr<navsafe::VecEnv> env_;
  std::vector<navsafe::Action> actions_;
  std::vector<double> t_;
  double total_us_ = 0;
};

// Lockstep rounds and in-process rounds alternate in this many blocks.
constexpr int kBlocks = 10;

// ------------------------------------------------------------- ping-pong --

struct PingPongEntities {
  fdds::DomainParticipant* p = nullptr;
  fdds::Publisher* pub = nullptr;
  fdds::Subscriber* sub = nullptr;
  fdds::DataWriter* w = nullptr;
  fdds::DataReader* r = nullptr;
};

navsafe::dds::DdsOptions DdsOf(const Options& o, int domain, const std::string& partition) {
  navsafe::dds::DdsOptions d;
  d.domain_id = domain;
  d.partition = partition;
  navsafe::dds::ParseTransport(o.transport, &d.transport);
  return d;
}

// The lockstep client's options; secured: as the learner.
navsafe::dds::DdsOptions ClientDdsOf(const Options& o, int domain, const std::string& partition,
                                     bool secure) {
  navsafe::dds::DdsOptions d = DdsOf(o, domain, partition);
  if (secure) {
    d.security_dir = o.security_dir;
    d.security_role = navsafe::dds::Role::kLearner;
  }
  return d;
}

// The pong side: answers every ping in its listener with the reply type.
class PongListener : public fdds::DataReaderListener {
 public:
  PongListener(bool batched, int k) : batched_(batched) {
    reply_batch_.server_id("bench");
    reply_.server_id("bench");
    for (int i = 0; i < k; ++i) {
      navsafe::msg::ActionEntry e;
      e.env_id(uint32_t(i));
      reply_batch_.actions().push_back(e);
    }
  }
  fdds::DataWriter* w = nullptr;
  void on_data_available(fdds::DataReader* r) override {
    fdds::SampleInfo info;
    if (batched_) {
      while (r->take_next_sample(&batch_, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        for (size_t i = 0; i < reply_batch_.actions().size(); ++i) {
          reply_batch_.actions()[i].step(batch_.headers()[i].step());
          reply_batch_.actions()[i].v_mps(0.3);
        }
        w->write(&reply_batch_, fdds::HANDLE_NIL);
      }
    } else {
      while (r->take_next_sample(&obs_, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        reply_.env_id(obs_.env_id());
        reply_.step(obs_.header().step());
        reply_.v_mps(0.3);
        w->write(&reply_, fdds::HANDLE_NIL);
      }
    }
  }

 private:
  bool batched_;
  navsafe::msg::ObservationBatch batch_;
  navsafe::msg::Observation obs_;
  navsafe::msg::ActionBatch reply_batch_;
  navsafe::msg::Action reply_;
};

// The ping side: the listener signals the waiting thread, as the client does.
class PingListener : public fdds::DataReaderListener {
 public:
  explicit PingListener(bool batched) : batched_(batched) {}
  void on_data_available(fdds::DataReader* r) override {
    fdds::SampleInfo info;
    bool got = false;
    if (batched_) {
      while (r->take_next_sample(&batch_, &info) == ReturnCode_t::RETCODE_OK)
        got |= info.valid_data;
    } else {
      while (r->take_next_sample(&one_, &info) == ReturnCode_t::RETCODE_OK) got |= info.valid_data;
    }
    if (!got) return;
    {
      std::lock_guard<std::mutex> lock(mu);
      ++answers;
    }
    cv.notify_one();
  }
  std::mutex mu;
  std::condition_variable cv;
  uint64_t answers = 0;
  std::atomic<int> matched{0};

 private:
  bool batched_;
  navsafe::msg::ActionBatch batch_;
  navsafe::msg::Action one_;
};

class MatchCounter : public fdds::DataWriterListener {
 public:
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    n += s.current_count_change;
  }
  std::atomic<int> n{0};
};

Status MakeEntities(const navsafe::dds::DdsOptions& d, bool ping, bool batched,
                    fdds::DataWriterListener* wl, fdds::DataReaderListener* rl,
                    PingPongEntities* e) {
  namespace nd = navsafe::dds;
  NAVSAFE_RETURN_IF_ERROR(nd::CreateParticipant(d, nullptr, fdds::StatusMask::none(), &e->p));
  fdds::Topic *t_out, *t_in;
  if (batched) {
    NAVSAFE_RETURN_IF_ERROR(nd::GetTopicOf<navsafe::msg::ObservationBatchPubSubType>(
        e->p, nd::kTopicObservationBatch, ping ? &t_out : &t_in));
    NAVSAFE_RETURN_IF_ERROR(nd::GetTopicOf<navsafe::msg::ActionBatchPubSubType>(
        e->p, nd::kTopicActionBatch, ping ? &t_in : &t_out));
  } else {
    NAVSAFE_RETURN_IF_ERROR(nd::GetTopicOf<navsafe::msg::ObservationPubSubType>(
        e->p, nd::kTopicObservation, ping ? &t_out : &t_in));
    NAVSAFE_RETURN_IF_ERROR(nd::GetTopicOf<navsafe::msg::ActionPubSubType>(e->p, nd::kTopicAction,
                                                                           ping ? &t_in : &t_out));
  }
  NAVSAFE_RETURN_IF_ERROR(nd::CreatePublisher(e->p, d.partition, &e->pub));
  NAVSAFE_RETURN_IF_ERROR(nd::CreateSubscriber(e->p, d.partition, &e->sub));
  const char* wprof =
      batched ? nd::kQosBatchWriter : (ping ? nd::kQosObservationWriter : nd::kQosActionWriter);
  const char* rprof =
      batched ? nd::kQosBatchReader : (ping ? nd::kQosActionReader : nd::kQosObservationReader);
  NAVSAFE_RETURN_IF_ERROR(
      nd::CreateWriter(e->pub, t_out, wprof, wl, fdds::StatusMask::publication_matched(), &e->w));
  NAVSAFE_RETURN_IF_ERROR(
      nd::CreateReader(e->sub, t_in, rprof, rl, fdds::StatusMask::data_available(), &e->r));
  return Status::Ok();
}

int PongMain(const Options& o) {
  PongListener l(o.batched, o.k);
  PingPongEntities e;
  MatchCounter mc;
  Status st = MakeEntities(DdsOf(o, o.domain, o.partition), false, o.batched, &mc, &l, &e);
  if (!st.ok()) {
    std::fprintf(stderr, "pong: %s\n", st.ToString().c_str());
    return 1;
  }
  l.w = e.w;
  // Runs until the parent kills it (PR_SET_PDEATHSIG covers a crash).
  for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));
}

Stats PingPong(const Options& o, const char* self, int k, bool batched, int dim, int domain,
               const std::string& partition, std::string* err) {
  navsafe::server::ChildProcess pong;
  Status st;
  {
    OnStepCpu on_step;  // the pong, as the server
    st = pong.Start({self, "--pong", "--domain", std::to_string(domain), "--partition", partition,
                     "--transport", o.transport, "--k", std::to_string(k), "--mode",
                     batched ? "batch" : "single", "--dim", std::to_string(dim)},
                    {}, "/tmp/navsafe-bench-pong.log");
  }
  if (!st.ok()) {
    *err = st.ToString();
    return Stats();
  }
  PingListener l(batched);
  MatchCounter mc;
  PingPongEntities e;
  st = MakeEntities(DdsOf(o, domain, partition), true, batched, &mc, &l, &e);
  if (!st.ok()) {
    *err = st.ToString();
    return Stats();
  }
  // Wait for both directions to match: our writer, and the pong's answers.
  const auto end = Clock::now() + std::chrono::seconds(20);
  while (mc.n.load() < 1 && Clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  navsafe::msg::ObservationBatch b;
  navsafe::msg::Observation one;
  b.server_id("bench");
  b.obs_dim(uint32_t(dim));
  for (int i = 0; i < k; ++i) {
    navsafe::msg::StepHeader h;
    h.env_id(uint32_t(i));
    b.headers().push_back(h);
  }
  b.obs().assign(size_t(k) * size_t(dim), 1.0f);
  one.server_id("bench");
  one.obs().assign(size_t(dim), 1.0f);
  std::vector<double> t;
  const int warm = 200;
  const int total = std::max(o.rounds, 2000) + warm;
  bool ok = true;
  for (int r = 0; r < total && ok; ++r) {
    uint64_t before;
    {
      std::lock_guard<std::mutex> lock(l.mu);
      before = l.answers;
    }
    const double t0 = NowUs();
    if (batched) {
      for (auto& h : b.headers()) h.step(uint32_t(r));
      e.w->write(&b, fdds::HANDLE_NIL);
    } else {
      one.header().step(uint32_t(r));
      e.w->write(&one, fdds::HANDLE_NIL);
    }
    std::unique_lock<std::mutex> lock(l.mu);
    // The first pings may go out before the pong's writer matched us: retry.
    ok = l.cv.wait_for(lock, std::chrono::milliseconds(r < warm ? 500 : 5000), [&] {
      return l.answers > before;
    }) || r < warm;
    if (r >= warm) t.push_back(NowUs() - t0);
  }
  if (!ok) *err = "ping-pong: no answer";
  navsafe::dds::DeleteParticipant(e.p);
  pong.Kill();
  return Summarise(t);
}

// -------------------------------------------------------------- lockstep --

struct LockstepResult {
  Stats rtt;
  Stats compute;
  double steps_per_s = 0;
};

LockstepResult Lockstep(const Options& o, int k, bool batched, bool shm, int groups, bool secure,
                        int domain, const std::string& partition, InProcess* inproc,
                        std::string* err) {
  LockstepResult res;
  const std::string cfg_path = "/tmp/navsafe-bench-dds-" + std::to_string(getpid()) + ".pbtxt";
  {
    std::ofstream f(cfg_path);
    f << "env_config: \"" << ModelPath() << "\"\nnum_envs: " << k << "\nthreads: " << o.threads
      << "\nbase_seed: 11\nworld_state_every: 0\n";
  }
  navsafe::server::ChildProcess srv;
  Status st;
  {
    OnStepCpu on_step;  // the server and all its threads
    st = srv.Start(
        {NAVSAFE_SERVER_EXE, "--config", cfg_path, "--domain", std::to_string(domain),
         "--partition", partition, "--transport", o.transport, "--log-level", "warn"},
        {{"NAVSAFE_SERVER_ID", ""}, {"NAVSAFE_SECURITY", secure ? o.security_dir : std::string()}},
        "/tmp/navsafe-bench-server.log");
  }
  if (!st.ok()) {
    *err = st.ToString();
    return res;
  }
  navsafe::client::ClientOptions co;
  co.apply_environment = false;
  co.dds = ClientDdsOf(o, domain, partition, secure);
  std::unique_ptr<navsafe::client::Client> c;
  st = navsafe::client::Client::Create(co, &c);
  if (st.ok()) st = c->WaitForServers(1, 20.0);
  std::vector<navsafe::client::EnvRef> envs;
  if (st.ok()) {
    const std::string id = c->Servers()[0].server_id;
    for (int i = 0; i < k; ++i) envs.push_back({id, i});
    navsafe::client::AttachOptions ao;
    ao.batched = batched;
    ao.shm = shm;
    st = c->Attach(envs, ao);
  }
  if (st.ok() && shm) {
    // The case measures the channel: make sure the server granted it.
    navsafe::client::ServerInfo si;
    c->Server(envs[0].server_id, &si);
    for (int w = 0; w < 40 && st.ok() && si.status.counters().shm_grants() == 0; ++w) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      c->Server(envs[0].server_id, &si);
    }
    if (si.status.counters().shm_grants() == 0)
      st = Status::Unavailable("the server did not grant its shared-memory channel");
  }
  if (!st.ok()) {
    *err = st.ToString() + "\n" + srv.ReadLog();
    return res;
  }
  std::vector<navsafe::Action> actions(static_cast<size_t>(k));
  std::vector<double> rtt, compute;
  const int warm = 100;
  const int block = std::max(o.rounds / kBlocks, 1);
  double total = 0;
  int64_t steps = 0;  // env steps in `total`
  std::vector<std::vector<int>> group(static_cast<size_t>(std::max(groups, 1)));
  for (int i = 0; i < k; ++i) group[size_t(i % std::max(groups, 1))].push_back(i);
  // One block: `n` rounds, recorded unless warm-up. Pipelined (groups > 1):
  // `groups` groups of slots in flight, each acted on as soon as its
  // observations are back (EnvPool-style asynchronous stepping; every env
  // still gets exactly one action per observation); the block fills the
  // pipeline and drains it, inside its time.
  auto run_block = [&](int n, bool record) {
    if (groups <= 1) {
      for (int r = 0; r < n && st.ok(); ++r) {
        const double c0 = NowUs();
        for (int i = 0; i < k; ++i)
          actions[size_t(i)] = PolicyAction(i, c->result(i).header.step());
        const double c1 = NowUs();
        st = c->Step(actions.data(), 10.0);
        const double c2 = NowUs();
        if (st.ok() && record) {
          rtt.push_back(c2 - c1);
          compute.push_back(c1 - c0);
          total += c2 - c0;
          steps += k;
        }
      }
      return;
    }
    std::vector<double> sent(group.size(), 0.0);
    const double t0 = NowUs();
    for (size_t g = 0; g < group.size() && st.ok(); ++g) {
      for (int i : group[g]) actions[size_t(i)] = PolicyAction(i, c->result(i).header.step());
      sent[g] = NowUs();
      st = c->SendActions(group[g], actions.data());
    }
    for (int r = 0; r < n && st.ok(); ++r) {
      for (size_t g = 0; g < group.size() && st.ok(); ++g) {
        st = c->AwaitStep(group[g], 10.0);
        const double back = NowUs();
        if (!st.ok()) break;
        if (record) rtt.push_back(back - sent[g]);
        for (int i : group[g]) actions[size_t(i)] = PolicyAction(i, c->result(i).header.step());
        const double c1 = NowUs();
        if (record) compute.push_back(c1 - back);
        sent[g] = c1;
        st = c->SendActions(group[g], actions.data());
      }
    }
    for (size_t g = 0; g < group.size() && st.ok(); ++g) st = c->AwaitStep(group[g], 10.0);
    if (st.ok() && record) {
      total += NowUs() - t0;
      steps += int64_t(k) * (n + 1);
    }
  };
  auto inproc_block = [&](int n, bool record) {
    OnStepCpu on_step;
    inproc->Rounds(n, record);
  };
  // Each block starts with a few unrecorded rounds: the side that was idle
  // wakes from its futex, its caches are cold. Neither is a cost of
  // training, where the server never waits out another block.
  const int lead = std::max(block / 10, 10);
  inproc_block(warm, false);
  run_block(warm, false);
  for (int b = 0; b < kBlocks && st.ok(); ++b) {
    inproc_block(lead, false);
    inproc_block(block, true);
    run_block(lead, false);
    run_block(block, true);
  }
  if (!st.ok()) *err = st.ToString();
  res.rtt = Summarise(rtt);
  res.compute = Summarise(compute);
  res.steps_per_s = total > 0 ? double(steps) / (total * 1e-6) : 0.0;
  c.reset();
  srv.Stop(5.0);
  std::remove(cfg_path.c_str());
  return res;
}

// The command line into `o`; -1 to go on, else the exit code (1: a bad
// command line).
int ParseArgs(int argc, char** argv, Options* o) {
  namespace cli = navsafe::cli;
  CLI::App app(
      "The DDS service's cost: per K, the in-process step, a DDS ping-pong and the lockstep "
      "round trip through navsafe-server (docs/performance.md).",
      "navsafe-bench-dds");
  cli::Configure(&app);
  cli::AddParsed(
      &app, "--ks",
      [o](const std::string& v) {
        o->ks.clear();
        std::stringstream ss(v);
        std::string item;
        while (std::getline(ss, item, ',')) {
          long long k = 0;
          std::string err;
          if (!navsafe::ParseIntArg("--ks", item, 1, 64, &k, &err)) return err;
          o->ks.push_back(int(k));
        }
        return o->ks.empty() ? "--ks '" + v + "': no K given" : std::string();
      },
      "Env counts K per server", "K,K,...")
      ->default_str("1,4,16");
  cli::AddInt(&app, "--rounds", &o->rounds, 1, 100000000, "Rounds per case (at least 100)");
  cli::AddInt(&app, "--threads", &o->threads, 1, 64, "Server threads");
  cli::AddChoice(&app, "--transport", &o->transport, {"shm_udp", "udp", "loopback"},
                 "DDS transports");
  cli::AddInt(&app, "--pipeline", &o->pipeline, 1, 64,
              "> 1: also a case with this many groups of slots in flight (K >= 8)");
  cli::AddFlag(&app, "--json", &o->json, "One JSON line per case");
  bool no_shm = false, no_pin = false;
  cli::AddFlag(&app, "--no-shm", &no_shm, "Leave out the shared-memory channel cases");
  cli::AddFlag(&app, "--no-pin", &no_pin, "Leave placement to the scheduler");
  cli::AddFlag(&app, "--secure", &o->secure,
               "Also the lockstep cases over DDS with DDS Security (identities made in a "
               "temporary directory); last column: secured / unsecured RTT");
  cli::AddString(&app, "--security-dir", &o->security_dir,
                 "With --secure: this directory (`navsafe security init`) instead of a "
                 "temporary one");
  // The ping-pong child (started by the benchmark itself): not in --help.
  cli::AddFlag(&app, "--pong", &o->pong, "")->group("");
  cli::AddInt(&app, "--domain", &o->domain, 0, 232, "")->group("");
  cli::AddString(&app, "--partition", &o->partition, "")->group("");
  cli::AddInt(&app, "--k", &o->k, 1, 64, "")->group("");
  cli::AddParsed(
      &app, "--mode",
      [o](const std::string& v) {
        o->batched = v == "batch";
        return std::string();
      },
      "")
      ->group("");
  cli::AddInt(&app, "--dim", &o->dim, 1, 1 << 20, "")->group("");
  const int rc = cli::Parse(&app, argc, argv, 1);
  o->rounds = std::max(100, o->rounds);
  o->shm = !no_shm;
  o->pin = !no_pin;
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (const int rc = ParseArgs(argc, argv, &o); rc >= 0) return rc;
  if (o.pong) return PongMain(o);
  SetUpPlacement(o);
  std::random_device rd;
  const int domain = 201 + int(unsigned(getpid()) % 30u);
  auto model = std::make_shared<navsafe::Model>();
  if (!navsafe::LoadModel(ModelPath(), model.get()).ok()) {
    std::fprintf(stderr, "cannot load %s\n", ModelPath().c_str());
    return 1;
  }
  const int dim = navsafe::MakeObsLayout(*model).size;
  struct Case {
    int k;
    bool batched;
    int groups;   // > 1: pipelined groups of slots in flight
    bool shm;     // batches through the shared-memory channel
    bool secure;  // DDS Security on (server and client)
  };
  // --secure: one CA and identities for the whole run, removed at the end.
  struct SecurityDir {
    std::string path;
    ~SecurityDir() {
      std::error_code ec;
      if (!path.empty()) std::filesystem::remove_all(path, ec);
    }
  } secdir;
  if (o.secure && o.security_dir.empty()) {
    char tmpl[] = "/tmp/navsafe-bench-dds-sec-XXXXXX";
    if (mkdtemp(tmpl) == nullptr) {
      std::fprintf(stderr, "cannot make a temporary directory\n");
      return 1;
    }
    secdir.path = tmpl;
    const Status st = navsafe::dds::InitSecurityDir(secdir.path, navsafe::dds::InitOptions{});
    if (!st.ok()) {
      std::fprintf(stderr, "security init: %s\n", st.ToString().c_str());
      return 1;
    }
    o.security_dir = secdir.path;
  }
  std::vector<Case> cases;
  for (int k : o.ks) {
    if (k == 1) cases.push_back({1, false, 1, false, false});
    if (k == 1 && o.secure) cases.push_back({1, false, 1, false, true});
    cases.push_back({k, true, 1, false, false});
    if (o.secure) cases.push_back({k, true, 1, false, true});
    if (k >= 8 && o.pipeline > 1) cases.push_back({k, true, o.pipeline, false, false});
    if (o.shm) cases.push_back({k, true, 1, true, false});
    if (o.shm && k >= 8 && o.pipeline > 1) cases.push_back({k, true, o.pipeline, true, false});
  }
  // Unsecured lockstep RTT median per (K, batched): the secured case's
  // reference.
  std::map<std::pair<int, bool>, double> plain_rtt;
  if (!o.json) {
    std::printf("navsafe-bench-dds: transport %s, %d server thread(s), %d rounds, obs %d floats, ",
                o.transport.c_str(), o.threads, o.rounds, dim);
    if (g_place.on) {
      std::printf("stepping pinned to CPU %d (server, in-process), client to CPU %d\n",
                  g_place.step_cpu, g_place.client_cpu);
    } else {
      std::printf("not pinned\n");
    }
    std::printf("%-4s %-7s | %-19s | %-19s | %-19s | %7s | %-23s | %6s\n", "K", "topics",
                "in-process us", "ping-pong us", "lockstep RTT us", "client",
                "steps/s (dds/inproc)", "ovh");
    std::printf("%-4s %-7s | %9s %9s | %9s %9s | %9s %9s | %7s | %11s %11s | %6s\n", "", "",
                "median", "p99", "median", "p99", "median", "p99", "us", "dds", "inproc", "");
  }
  int failures = 0;
  Stats last_pp;  // a pipelined case reuses the ping-pong of its K
  for (const Case& cs : cases) {
    const std::string partition = "bench-" + std::to_string(getpid()) + "-" + std::to_string(cs.k) +
                                  (cs.batched ? "b" : "s") + std::to_string(cs.groups) +
                                  (cs.shm ? "m" : "") + (cs.secure ? "x" : "") + "-" +
                                  std::to_string(rd() % 10000);
    const std::string label =
        std::string(!cs.batched     ? "per-env"
                    : cs.groups > 1 ? (cs.shm ? "shm/" : "batch/") + std::to_string(cs.groups)
                    : cs.shm        ? "shm"
                                    : "batch") +
        (cs.secure ? "+sec" : "");
    InProcess inproc(o, cs.k);
    std::string err;
    if (!inproc.ok()) {
      std::fprintf(stderr, "K=%d %s: cannot build the in-process envs\n", cs.k, label.c_str());
      ++failures;
      continue;
    }
    const Stats pp =
        cs.groups > 1 || cs.shm || cs.secure
            ? last_pp
            : PingPong(o, argv[0], cs.k, cs.batched, dim, domain, partition + "-pp", &err);
    last_pp = pp;
    const LockstepResult ls = Lockstep(o, cs.k, cs.batched, cs.shm, cs.groups, cs.secure, domain,
                                       partition, &inproc, &err);
    const Stats in = inproc.stats();
    const double inproc_sps = inproc.steps_per_s();
    if (!err.empty()) {
      std::fprintf(stderr, "K=%d %s: %s\n", cs.k, label.c_str(), err.c_str());
      ++failures;
      continue;
    }
    // The overhead is defined for one round trip at a time; a pipelined
    // case reports throughput (its RTT includes the other group's turn). A
    // secured case reports its RTT over the unsecured one instead (the
    // ping-pong is unsecured).
    if (!cs.secure && !cs.shm && cs.groups <= 1) plain_rtt[{cs.k, cs.batched}] = ls.rtt.median_us;
    const auto plain = plain_rtt.find({cs.k, cs.batched});
    const double secure_ratio = cs.secure && plain != plain_rtt.end() && plain->second > 0
                                    ? ls.rtt.median_us / plain->second
                                    : 0.0;
    const bool has_ovh = cs.groups <= 1 && pp.median_us > 0 && !cs.secure;
    const double overhead =
        has_ovh ? (ls.rtt.median_us - in.median_us - ls.compute.median_us) / pp.median_us : 0.0;
    const double ratio = inproc_sps > 0 ? ls.steps_per_s / inproc_sps : 0.0;
    if (o.json) {
      std::printf(
          "{\"k\": %d, \"topics\": \"%s\", \"groups\": %d, \"transport\": \"%s\", "
          "\"server_threads\": %d, \"rounds\": %d, \"obs_floats\": %d, \"pinned\": %s, "
          "\"inproc_step_median_us\": %.2f, \"inproc_step_p99_us\": %.2f, "
          "\"pingpong_median_us\": %.2f, \"pingpong_p99_us\": %.2f, "
          "\"lockstep_rtt_median_us\": %.2f, \"lockstep_rtt_p99_us\": %.2f, "
          "\"client_compute_median_us\": %.3f, \"dds_steps_per_s\": %.1f, "
          "\"inproc_steps_per_s\": %.1f, \"throughput_ratio\": %.3f, "
          "\"protocol_overhead\": %s, \"secure\": %s, \"secure_rtt_ratio\": %s}\n",
          cs.k,
          !cs.batched ? "per-env"
          : cs.shm    ? "shm"
                      : "batch",
          cs.groups, o.transport.c_str(), o.threads, o.rounds, dim, g_place.on ? "true" : "false",
          in.median_us, in.p99_us, pp.median_us, pp.p99_us, ls.rtt.median_us, ls.rtt.p99_us,
          ls.compute.median_us, ls.steps_per_s, inproc_sps, ratio,
          has_ovh ? std::to_string(overhead).c_str() : "null", cs.secure ? "true" : "false",
          secure_ratio > 0 ? std::to_string(secure_ratio).c_str() : "null");
    } else {
      char ovh[16];
      if (has_ovh) {
        std::snprintf(ovh, sizeof(ovh), "%6.2f", overhead);
      } else if (secure_ratio > 0) {
        std::snprintf(ovh, sizeof(ovh), "x%5.2f", secure_ratio);
      } else {
        std::snprintf(ovh, sizeof(ovh), "%6s", "-");
      }
      std::printf(
          "%-4d %-7s | %9.1f %9.1f | %9.1f %9.1f | %9.1f %9.1f | %7.2f | %11.0f %11.0f | %s"
          "   (throughput %.0f%%)\n",
          cs.k, label.c_str(), in.median_us, in.p99_us, pp.median_us, pp.p99_us, ls.rtt.median_us,
          ls.rtt.p99_us, ls.compute.median_us, ls.steps_per_s, inproc_sps, ovh, 100.0 * ratio);
    }
    std::fflush(stdout);
  }
  if (!o.json) {
    std::printf(
        "ovh = (lockstep RTT - in-process step - client compute) / ping-pong RTT (medians); "
        "batch/G = G groups of slots in flight (pipelined, RTT per group); "
        "+sec = DDS Security on, its last column the secured / unsecured lockstep RTT "
        "(medians, target <= 1.3); "
        "targets: ovh <= 1.3, K=16 throughput >= 70%%\n");
  }
  return failures == 0 ? 0 : 2;
}
