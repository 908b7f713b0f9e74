// _navsafe: the C++ side of navsafe's Python package (python/navsafe/).
//
//   _VecEnv   the in-process VecEnv (common/): one C++ call per batch step,
//             the GIL released while it runs, observations as read-only
//             zero-copy numpy views of the VecEnv's buffers;
//   Policy    a checkpoint's deterministic policy (agent/): a batch of
//             observations to actions;
//   _evaluate the results benchmark of navsafe-bench-policy
//             (evaluator/bench_run.h) with any Python callable as the policy.
//
// Bad input from Python (wrong shape or dtype, NaN/inf, a missing file, a
// bad name) raises ValueError, TypeError, OSError or RuntimeError; nothing
// here aborts the interpreter. Thread-safety: each object serialises its own
// calls (a second thread calling into a busy object gets RuntimeError).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/checkpoint.h"
#include "navsafe/agent/parallel.h"
#ifdef NAVSAFE_PY_WITH_DDS
#include "navsafe/agent/dds_backend.h"
#endif
#include "navsafe/agent/policy.h"
#include "navsafe/common/model.h"
#include "navsafe/common/vec_env.h"
#include "navsafe/evaluator/bench_run.h"
#include "navsafe/evaluator/results_io.h"

namespace py = pybind11;

namespace navsafe {
namespace python {
namespace {

// Raises the Python exception that fits `st` (the GIL must be held).
[[noreturn]] void Raise(const Status& st) {
  PyObject* type = PyExc_RuntimeError;
  switch (st.code()) {
    case Status::kInvalidArgument:
      type = PyExc_ValueError;
      break;
    case Status::kNotFound:
      type = PyExc_FileNotFoundError;
      break;
    case Status::kIoError:
    case Status::kCorrupt:
      type = PyExc_OSError;
      break;
    case Status::kUnavailable:
      type = PyExc_ConnectionError;
      break;
    default:
      break;
  }
  PyErr_SetString(type, st.message().c_str());
  throw py::error_already_set();
}
[[noreturn]] void RaiseType(PyObject* type, const std::string& m) {
  PyErr_SetString(type, m.c_str());
  throw py::error_already_set();
}
void Check(const Status& st) {
  if (!st.ok()) Raise(st);
}

std::string ShapeString(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) {
    if (d) s += ", ";
    s += std::to_string(a.shape(d));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// `obj` as a C-contiguous float array of shape (rows, cols), or (cols,) when
// allow_1d (then *was_1d). float32 and float64 are accepted (float64 is
// converted); any other dtype is a TypeError, another shape or a non-finite
// entry a ValueError naming `what`.
template <typename T>
py::array_t<T, py::array::c_style> FloatRows(const py::handle& obj, const char* what,
                                             py::ssize_t rows, py::ssize_t cols, bool allow_1d,
                                             bool* was_1d) {
  py::array a = py::array::ensure(obj);
  if (!a) {
    PyErr_Clear();
    RaiseType(PyExc_TypeError, std::string(what) + " must be a numpy array of floats");
  }
  const char kind = a.dtype().kind();
  if (kind != 'f' || (a.itemsize() != 4 && a.itemsize() != 8)) {
    RaiseType(PyExc_TypeError, std::string(what) + " must be float32 or float64, got " +
                                   std::string(py::str(a.dtype())));
  }
  const bool one = allow_1d && a.ndim() == 1 && (rows < 0 || rows == 1) && a.shape(0) == cols;
  if (was_1d) *was_1d = one;
  const bool ok = one || (a.ndim() == 2 && (rows < 0 || a.shape(0) == rows) && a.shape(1) == cols);
  if (!ok) {
    const std::string want = "(" + (rows < 0 ? std::string("n") : std::to_string(rows)) + ", " +
                             std::to_string(cols) + ")";
    RaiseType(PyExc_ValueError,
              std::string(what) + " must have shape " + want + ", got " + ShapeString(a));
  }
  auto out = py::array_t<T, py::array::c_style>::ensure(a);
  if (!out) throw py::error_already_set();
  const T* p = out.data();
  const py::ssize_t total = out.size();
  for (py::ssize_t k = 0; k < total; ++k) {
    if (!std::isfinite(p[k])) {
      const py::ssize_t r = one ? 0 : k / cols, c = k % cols;
      RaiseType(PyExc_ValueError,
                std::string(what) +
                    (one ? "[" + std::to_string(c) + "]"
                         : "[" + std::to_string(r) + ", " + std::to_string(c) + "]") +
                    " is " + std::to_string(p[k]) + ": every entry must be finite");
    }
  }
  return out;
}

// Loads an EnvConfig from a comma-separated file list (profile, overlays).
config::EnvConfig LoadEnv(const std::string& files) {
  config::EnvConfig env;
  Check(LoadEnvConfig(files, &env));
  return env;
}

agent::pb::Variant VariantOf(const std::string& name) {
  agent::pb::Variant v;
  Check(agent::ParseVariant(name, &v));
  return v;
}

// A non-blocking lock that turns concurrent use into a Python error.
class Busy {
 public:
  explicit Busy(std::mutex& mu, const char* what) : lock_(mu, std::try_to_lock) {
    if (!lock_.owns_lock()) {
      RaiseType(PyExc_RuntimeError,
                std::string(what) + " is in use by another thread (one caller at a time)");
    }
  }

 private:
  std::unique_lock<std::mutex> lock_;
};

// A numpy view of `rows × cols` floats at `data`, kept alive by `owner`.
py::array_t<float> View(const float* data, py::ssize_t rows, py::ssize_t cols,
                        const std::shared_ptr<VecEnv>& owner) {
  auto* keep = new std::shared_ptr<VecEnv>(owner);
  py::capsule base(keep, [](void* p) { delete static_cast<std::shared_ptr<VecEnv>*>(p); });
  py::array_t<float> a({rows, cols},
                       {cols * py::ssize_t(sizeof(float)), py::ssize_t(sizeof(float))}, data, base);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// What one env's step reports to Python (from a VecEnv or a remote backend).
struct StepRow {
  RewardTerms reward;
  Outcome outcome = Outcome::kRunning;
  bool done = false, truncated = false, clamped = false, rejected = false, valid = true;
  double min_scan_m = 0.0;
  Action applied;
  double episode_return = 0.0;  // of the episode that ended (done)
  int32_t episode_length = 0;
};

// `actions` (n, 2) float32/float64, finite, into *out.
void ReadActions(const py::handle& actions, int n, std::vector<Action>* out) {
  auto a = FloatRows<double>(actions, "actions", n, 2, n == 1, nullptr);
  const double* p = a.data();
  out->resize(size_t(n));
  for (int i = 0; i < n; ++i) (*out)[size_t(i)] = Action{p[2 * i], p[2 * i + 1]};
}

// step()'s (obs, rewards, terminations, truncations, infos); each array but
// obs and final_obs fresh.
py::tuple StepTuple(py::object obs, py::object final_obs, const std::vector<StepRow>& rows) {
  const py::ssize_t n = static_cast<py::ssize_t>(rows.size());
  py::array_t<double> rewards(n), r_s(n), r_c(n), r_p(n), r_sz(n), r_dz(n), r_near(n), min_scan(n),
      ep_r(n);
  py::array_t<bool> term(n), trunc(n), done(n), clamped(n), rejected(n), valid(n);
  py::array_t<int32_t> outcome(n), ep_l(n);
  py::array_t<double> applied({n, py::ssize_t(2)});
  auto R = rewards.mutable_unchecked<1>();
  auto Rs = r_s.mutable_unchecked<1>(), Rc = r_c.mutable_unchecked<1>(),
       Rp = r_p.mutable_unchecked<1>(), Rsz = r_sz.mutable_unchecked<1>(),
       Rdz = r_dz.mutable_unchecked<1>(), Rn = r_near.mutable_unchecked<1>(),
       Ms = min_scan.mutable_unchecked<1>(), Er = ep_r.mutable_unchecked<1>();
  auto T = term.mutable_unchecked<1>(), U = trunc.mutable_unchecked<1>(),
       D = done.mutable_unchecked<1>(), Cl = clamped.mutable_unchecked<1>(),
       Rj = rejected.mutable_unchecked<1>(), V = valid.mutable_unchecked<1>();
  auto O = outcome.mutable_unchecked<1>(), El = ep_l.mutable_unchecked<1>();
  auto A = applied.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const StepRow& s = rows[size_t(i)];
    R(i) = s.reward.total;
    Rs(i) = s.reward.arrival;
    Rc(i) = s.reward.collision;
    Rp(i) = s.reward.progress;
    Rsz(i) = s.reward.static_zone;
    Rdz(i) = s.reward.dynamic_zone;
    Rn(i) = s.reward.near_obstacle;
    Ms(i) = s.min_scan_m;
    D(i) = s.done;
    T(i) = s.done && !s.truncated;
    U(i) = s.done && s.truncated;
    Cl(i) = s.clamped;
    Rj(i) = s.rejected;
    V(i) = s.valid;
    O(i) = static_cast<int32_t>(s.outcome);
    Er(i) = s.episode_return;
    El(i) = s.episode_length;
    A(i, 0) = s.applied.v_mps;
    A(i, 1) = s.applied.w_radps;
  }
  py::dict info;
  info["r_s"] = r_s;
  info["r_c"] = r_c;
  info["r_p"] = r_p;
  info["r_sz"] = r_sz;
  info["r_dz"] = r_dz;
  info["r_near_obstacle"] = r_near;
  info["outcome"] = outcome;
  info["min_scan_m"] = min_scan;
  info["applied_action"] = applied;
  info["action_clamped"] = clamped;
  info["action_rejected"] = rejected;
  info["valid"] = valid;
  // The finished envs' last observations (rows valid where _final_obs).
  info["final_obs"] = final_obs;
  info["_final_obs"] = done;
  py::dict episode;
  episode["r"] = ep_r;
  episode["l"] = ep_l;
  info["episode"] = episode;
  info["_episode"] = done;
  return py::make_tuple(obs, rewards, term, trunc, info);
}

// ---------------------------------------------------------------------------
// _VecEnv
class PyVecEnv {
 public:
  PyVecEnv(const std::string& env_files, const std::string& variant, int num_envs, uint64_t seed,
           int num_humans, const std::string& benchmark_set, bool copy, int threads)
      : seed_(seed), copy_(copy) {
    if (threads != 1 && threads != 2) {
      RaiseType(PyExc_ValueError, "threads must be 1 or 2, got " + std::to_string(threads));
    }
    if (num_envs < 1 || num_envs > 65536) {
      RaiseType(PyExc_ValueError,
                "num_envs must be in [1, 65536], got " + std::to_string(num_envs));
    }
    if (num_humans < -1) {
      RaiseType(PyExc_ValueError, "num_humans must be >= 0 (or -1: the profile's), got " +
                                      std::to_string(num_humans));
    }
    config::EnvConfig env = LoadEnv(env_files);
    agent::pb::AgentConfig agent = agent::DefaultAgentConfig();
    agent::ApplyVariant(VariantOf(variant), &agent, &env);
    auto model = std::make_shared<Model>();
    Check(BuildModel(env, env_files, model.get()));
    model_ = model;
    opt_.num_envs = num_envs;
    opt_.num_humans = num_humans;
    if (!benchmark_set.empty()) {
      if (benchmark_set != "paper" && benchmark_set != "hard" && benchmark_set != "crossing") {
        RaiseType(PyExc_ValueError,
                  "benchmark must be paper, hard or crossing, got '" + benchmark_set + "'");
      }
      BenchmarkSetByName(benchmark_set, &opt_.benchmark_set);
      opt_.benchmark = true;
      opt_.evaluation_mode = true;
      opt_.stream = SeedStream::kEvaluation;
    }
    layout_ = MakeObsLayout(*model_);
    n_ = num_envs;
    actions_.resize(size_t(n_));
    ep_return_.assign(size_t(n_), 0.0);
    ep_length_.assign(size_t(n_), 0);
    // Two threads: each step's batch in two halves (VecEnv::StepRange), as
    // the trainer does; the episodes are the same either way.
    if (threads == 2) par_ = std::make_unique<agent::Parallel2>(true);
  }

  int num_envs() const { return n_; }
  int obs_dim() const { return layout_.size; }
  const ObsLayout& layout() const { return layout_; }
  const Model& model() const { return *model_; }
  uint64_t seed() const { return seed_; }

  // Starts every env's next episode; a fresh VecEnv for `seed` (buffers of
  // the previous one stay alive as long as a view of them does).
  py::array_t<float> Reset(std::optional<uint64_t> seed, std::optional<int> num_humans) {
    Busy busy(mu_, "this env");
    if (num_humans) {
      if (*num_humans < 0) {
        RaiseType(PyExc_ValueError, "num_humans must be >= 0, got " + std::to_string(*num_humans));
      }
      opt_.num_humans = *num_humans;
    }
    // Without a seed, each reset after the first draws a new base seed from
    // the last one (reproducible, and not the same episodes again).
    if (seed) {
      seed_ = *seed;
    } else if (venv_) {
      seed_ = EpisodeSeed(SeedStream::kTraining, seed_, uint64_t(1) << 40);
    }
    opt_.base_seed = seed_;
    auto venv = std::make_shared<VecEnv>(model_, opt_);
    venv->SetEpisodeCallback([this](int i, Outcome, double ret, int steps) {
      ep_return_[size_t(i)] = ret;
      ep_length_[size_t(i)] = steps;
    });
    Status st;
    {
      py::gil_scoped_release release;
      st = venv->ResetAll();
    }
    Check(st);
    venv_ = std::move(venv);
    return Obs(venv_->obs());
  }

  void SetNumHumans(int n) {
    Busy busy(mu_, "this env");
    if (n < 0) RaiseType(PyExc_ValueError, "num_humans must be >= 0, got " + std::to_string(n));
    opt_.num_humans = n;
    if (venv_) venv_->SetNumHumans(n);
  }

  // (obs, rewards, terminations, truncations, infos); see navsafe/vector.py.
  py::tuple Step(const py::handle& actions) {
    Busy busy(mu_, "this env");
    if (!venv_) RaiseType(PyExc_RuntimeError, "step() before reset(): call reset() first");
    ReadActions(actions, n_, &actions_);
    {
      py::gil_scoped_release release;
      VecEnv& v = *venv_;
      const Action* a = actions_.data();
      if (par_ && n_ >= 2) {
        const int half = n_ / 2;
        par_->Run([&] { v.StepRange(0, half, a); }, [&] { v.StepRange(half, n_, a); });
      } else {
        v.Step(a);
      }
    }
    rows_.resize(size_t(n_));
    for (int i = 0; i < n_; ++i) {
      const StepInfo& s = venv_->info(i);
      StepRow& r = rows_[size_t(i)];
      r.reward = s.reward;
      r.outcome = s.outcome;
      r.done = s.done;
      r.truncated = s.truncated;
      r.clamped = s.action_clamped;
      r.rejected = s.action_rejected;
      r.valid = true;
      r.min_scan_m = s.min_scan_m;
      r.applied = s.applied;
      r.episode_return = s.done ? ep_return_[size_t(i)] : 0.0;
      r.episode_length = s.done ? ep_length_[size_t(i)] : 0;
    }
    return StepTuple(Obs(venv_->obs()), Obs(venv_->final_obs(0)), rows_);
  }

 private:
  py::array_t<float> Obs(const float* data) {
    py::array_t<float> v = View(data, n_, layout_.size, venv_);
    if (!copy_) return v;
    return py::array_t<float>(py::module_::import("numpy").attr("array")(v));
  }

  std::shared_ptr<const Model> model_;
  VecEnvOptions opt_;
  ObsLayout layout_;
  int n_ = 0;
  uint64_t seed_ = 1;
  bool copy_ = false;
  std::shared_ptr<VecEnv> venv_;
  std::unique_ptr<agent::Parallel2> par_;  // threads=2
  std::vector<Action> actions_;
  std::vector<StepRow> rows_;
  std::vector<double> ep_return_;
  std::vector<int32_t> ep_length_;
  std::mutex mu_;
};

#ifdef NAVSAFE_PY_WITH_DDS
// ---------------------------------------------------------------------------
// _RemoteEnv: the same step over lockstep navsafe-server processes through
// agent::DdsBackend (the client library; a server's shared-memory channel on
// one host). Observations are copies: the backend's buffers live with its
// DDS participants, which close() releases.
class PyRemoteEnv {
 public:
  PyRemoteEnv(const std::string& env_files, const std::string& variant, int num_envs, uint64_t seed,
              const std::vector<std::string>& server_ids, int num_servers,
              const std::string& domain, const std::string& partition, const std::string& transport,
              bool shm, const std::string& seeding, double discovery_timeout_s,
              double step_timeout_s)
      : seed_(seed) {
    if (num_envs < 0) RaiseType(PyExc_ValueError, "num_envs must be >= 0 (0: every env)");
    if (num_servers < 1) RaiseType(PyExc_ValueError, "servers must be >= 1");
    if (!(discovery_timeout_s > 0) || !(step_timeout_s > 0)) {
      RaiseType(PyExc_ValueError, "timeouts must be > 0 seconds");
    }
    config::EnvConfig env = LoadEnv(env_files);
    agent::pb::AgentConfig agent = agent::DefaultAgentConfig();
    agent::ApplyVariant(VariantOf(variant), &agent, &env);
    auto model = std::make_shared<Model>();
    Check(BuildModel(env, env_files, model.get()));
    model_ = model;
    agent::DdsBackendOptions o;
    Check(agent::ResolveDdsOptions(domain, partition, transport, &o.dds));
    Check(agent::ParseDdsSeeding(seeding, &o.seeding));
    o.shm = shm;
    o.server_ids = server_ids;
    o.num_servers = server_ids.empty() ? num_servers : static_cast<int>(server_ids.size());
    o.num_envs = num_envs;
    o.base_seed = seed;
    o.discovery_timeout_s = discovery_timeout_s;
    o.step_timeout_s = step_timeout_s;
    Status st;
    {
      py::gil_scoped_release release;
      st = agent::DdsBackend::Create(o, model_, &backend_);
    }
    Check(st);
    layout_ = backend_->layout();
    n_ = backend_->num_envs();
  }

  int num_envs() const { return n_; }
  int obs_dim() const { return layout_.size; }
  const ObsLayout& layout() const { return layout_; }
  const Model& model() const { return *model_; }
  uint64_t seed() const { return seed_; }

  py::array_t<float> Reset(std::optional<uint64_t> seed, std::optional<int> num_humans) {
    Busy busy(mu_, "this env");
    Open();
    if (seed && *seed != seed_) {
      RaiseType(PyExc_ValueError,
                "a connected env's seed is connect()'s (" + std::to_string(seed_) +
                    "); reset(seed=" + std::to_string(*seed) + ") cannot change it");
    }
    if (num_humans) {
      if (*num_humans < 0) RaiseType(PyExc_ValueError, "num_humans must be >= 0");
      backend_->SetNumHumans(*num_humans);
    }
    Status st;
    {
      py::gil_scoped_release release;
      st = backend_->Reset();
    }
    Check(st);
    ep_return_.assign(size_t(n_), 0.0);
    ep_length_.assign(size_t(n_), 0);
    reset_ = true;
    return Copy(backend_->obs(), n_);
  }

  void SetNumHumans(int n) {
    Busy busy(mu_, "this env");
    Open();
    if (n < 0) RaiseType(PyExc_ValueError, "num_humans must be >= 0, got " + std::to_string(n));
    backend_->SetNumHumans(n);
  }

  py::tuple Step(const py::handle& actions) {
    Busy busy(mu_, "this env");
    Open();
    if (!reset_) RaiseType(PyExc_RuntimeError, "step() before reset(): call reset() first");
    ReadActions(actions, n_, &actions_);
    Status st;
    {
      py::gil_scoped_release release;
      st = backend_->Step(actions_.data());
    }
    Check(st);
    const int dim = layout_.size;
    py::array_t<float> fin({py::ssize_t(n_), py::ssize_t(dim)});
    float* f = fin.mutable_data();
    std::fill(f, f + size_t(n_) * dim, 0.0f);
    rows_.resize(size_t(n_));
    for (int i = 0; i < n_; ++i) {
      const agent::EnvStepResult& s = backend_->result(i);
      StepRow& r = rows_[size_t(i)];
      ep_return_[size_t(i)] += s.reward.total;
      ++ep_length_[size_t(i)];
      r.reward = s.reward;
      r.outcome = s.outcome;
      r.done = s.done;
      r.truncated = s.truncated;
      r.valid = s.valid;
      r.applied = Action{s.applied_v_mps, s.applied_w_radps};
      const Action& want = actions_[size_t(i)];
      r.clamped = s.valid && (std::abs(want.v_mps - r.applied.v_mps) > 1e-9 ||
                              std::abs(want.w_radps - r.applied.w_radps) > 1e-9);
      r.rejected = false;
      const float* seen = s.done ? backend_->final_obs(i) : backend_->obs() + size_t(i) * dim;
      r.min_scan_m = *std::min_element(seen + layout_.scan_offset,
                                       seen + layout_.scan_offset + layout_.num_beams);
      r.episode_return = s.done ? ep_return_[size_t(i)] : 0.0;
      r.episode_length = s.done ? ep_length_[size_t(i)] : 0;
      if (s.done) {
        std::copy(backend_->final_obs(i), backend_->final_obs(i) + dim, f + size_t(i) * dim);
        ep_return_[size_t(i)] = 0.0;
        ep_length_[size_t(i)] = 0;
      }
    }
    return StepTuple(Copy(backend_->obs(), n_), fin, rows_);
  }

  // The servers (id, envs) in slot order, and the backend's counters.
  py::list Servers() const {
    py::list l;
    if (backend_) {
      for (const auto& s : backend_->servers()) l.append(py::make_tuple(s.first, s.second));
    }
    return l;
  }
  py::dict Stats() const {
    py::dict d;
    if (!backend_) return d;
    const agent::DdsBackendStats& s = backend_->stats();
    d["steps"] = s.steps;
    d["server_losses"] = s.server_losses;
    d["rejoins"] = s.rejoins;
    d["rebinds"] = s.rebinds;
    d["invalid_transitions"] = s.invalid_transitions;
    d["substituted_actions"] = s.substituted_actions;
    d["reseeds"] = s.reseeds;
    d["active_envs"] = backend_->active_envs();
    return d;
  }

  void Close() {
    Busy busy(mu_, "this env");
    py::gil_scoped_release release;
    backend_.reset();
  }

 private:
  void Open() const {
    if (!backend_) RaiseType(PyExc_RuntimeError, "the env is closed");
  }
  py::array_t<float> Copy(const float* data, int rows) const {
    py::array_t<float> a({py::ssize_t(rows), py::ssize_t(layout_.size)});
    std::copy(data, data + size_t(rows) * layout_.size, a.mutable_data());
    return a;
  }

  std::shared_ptr<const Model> model_;
  std::unique_ptr<agent::DdsBackend> backend_;
  ObsLayout layout_;
  int n_ = 0;
  uint64_t seed_ = 1;
  bool reset_ = false;
  std::vector<Action> actions_;
  std::vector<StepRow> rows_;
  std::vector<double> ep_return_;
  std::vector<int32_t> ep_length_;
  std::mutex mu_;
};
#endif  // NAVSAFE_PY_WITH_DDS

// ---------------------------------------------------------------------------
// Policy
class PyPolicy {
 public:
  static std::unique_ptr<PyPolicy> Load(const std::string& path, const std::string& action) {
    auto p = std::unique_ptr<PyPolicy>(new PyPolicy());
    p->path_ = path;
    Check(agent::ReadCheckpointFile(path, &p->ckpt_));
    agent::Policy::DeterministicAction det;
    Check(agent::ParseDeterministicAction(action, &det));
    // The benchmark env of the checkpoint (navsafe-bench-policy's): its
    // layout and action box.
    auto model = std::make_shared<Model>();
    Check(BuildModel(BenchmarkEnvOf(p->ckpt_.env()), path + " (env)", model.get()));
    p->model_ = model;
    Check(agent::MakePolicyFromCheckpoint(p->ckpt_, MakeObsLayout(*model), &p->policy_));
    p->policy_->set_deterministic_action(det);
    p->box_ = agent::ActionBoxFrom(model->cfg.robot());
    return p;
  }

  int obs_dim() const { return policy_->layout().size; }
  std::string variant() const { return agent::VariantName(ckpt_.agent().variant()); }
  const std::string& path() const { return path_; }
  const agent::pb::Checkpoint& checkpoint() const { return ckpt_; }
  const agent::ActionBox& box() const { return box_; }

  // Deterministic actions [n × 2] (v [m/s], w [rad/s]) for obs [n × obs_dim]
  // (or [obs_dim] → [2]).
  py::array_t<double> Call(const py::handle& obs) {
    Busy busy(mu_, "this policy");
    bool one = false;
    auto o = FloatRows<float>(obs, "observations", -1, obs_dim(), true, &one);
    const int n = one ? 1 : static_cast<int>(o.shape(0));
    acts_.resize(size_t(n));
    if (n > 0) {
      py::gil_scoped_release release;
      policy_->Act(o.data(), n, true, nullptr, box_, acts_.data(), nullptr);
    }
    py::array_t<double> out = one ? py::array_t<double>(2) : py::array_t<double>({n, 2});
    double* q = out.mutable_data();
    for (int i = 0; i < n; ++i) {
      q[2 * i] = acts_[size_t(i)].v_mps;
      q[2 * i + 1] = acts_[size_t(i)].w_radps;
    }
    return out;
  }

 private:
  PyPolicy() = default;
  std::string path_;
  agent::pb::Checkpoint ckpt_;
  std::shared_ptr<const Model> model_;
  std::unique_ptr<agent::Policy> policy_;
  agent::ActionBox box_;
  std::vector<Action> acts_;
  std::mutex mu_;
};

// ---------------------------------------------------------------------------
// _evaluate: returns (result.json text, table1.md text).
py::tuple Evaluate(const py::object& policy, const std::string& set, int episodes, uint64_t seed,
                   const std::string& out_dir, const std::string& env_files,
                   const std::string& variant, const std::vector<std::string>& overlays,
                   const std::string& label, int humans, int num_envs,
                   const std::vector<std::string>& scenarios, const std::string& records) {
  if (!PyCallable_Check(policy.ptr())) {
    RaiseType(PyExc_TypeError, "policy must be callable: a batch of observations to actions");
  }
  if (set != "paper" && set != "hard" && set != "crossing" && set != "encounter" && set != "gap") {
    RaiseType(PyExc_ValueError,
              "set must be paper, hard, crossing, encounter or gap, got '" + set + "'");
  }
  if (episodes < 1) RaiseType(PyExc_ValueError, "episodes must be >= 1");
  if (num_envs < 1 || num_envs > 4096) RaiseType(PyExc_ValueError, "num_envs must be in [1, 4096]");
  if (humans < -1 || humans > 200) RaiseType(PyExc_ValueError, "humans must be in [0, 200]");
  if (humans >= 0 &&
      ((set != "paper" && set != "hard" && set != "crossing") || !scenarios.empty())) {
    RaiseType(PyExc_ValueError,
              "humans changes the people of the paper, hard or crossing set: not with set " + set +
                  " or scenarios");
  }
  std::string overlay_list;
  for (const auto& f : overlays) overlay_list += (overlay_list.empty() ? "" : ",") + f;

  // The env: a checkpoint's benchmark env (as navsafe-bench-policy), or a
  // profile's with `variant`.
  const PyPolicy* ckpt_policy =
      py::isinstance<PyPolicy>(policy) ? policy.cast<PyPolicy*>() : nullptr;
  config::EnvConfig env_cfg;
  std::string run_variant, source;
  agent::pb::AgentConfig agent_cfg;
  if (env_files.empty()) {
    if (!ckpt_policy) {
      RaiseType(PyExc_ValueError, "a callable policy needs profile= (the env it acts in)");
    }
    agent_cfg = ckpt_policy->checkpoint().agent();
    env_cfg = BenchmarkEnvOf(ckpt_policy->checkpoint().env());
    source = ckpt_policy->path() + " (env)";
  } else {
    // A checkpoint's policy keeps its own variant in another profile.
    agent_cfg = ckpt_policy ? ckpt_policy->checkpoint().agent() : agent::DefaultAgentConfig();
    config::EnvConfig profile = LoadEnv(env_files);
    agent::ApplyVariant(ckpt_policy ? agent_cfg.variant() : VariantOf(variant), &agent_cfg,
                        &profile);
    env_cfg = BenchmarkEnvOf(profile);
    source = env_files;
  }
  if (!overlay_list.empty()) {
    config::EnvConfig overlay = LoadEnv(overlay_list);
    OverlayEnvConfig(overlay, &env_cfg);
    agent::ApplyVariant(agent_cfg.variant(), &agent_cfg, &env_cfg);
  }
  run_variant = agent::VariantName(agent_cfg.variant());
  // A plain run: the true classes (navsafe-bench-policy without --class-shuffle).
  env_cfg.mutable_observation()->clear_class_permutation();
  env_cfg.mutable_observation()->set_class_permutation_per_episode(false);
  env_cfg.mutable_observation()->set_class_permutation_derangement(false);
  auto model = std::make_shared<Model>();
  Check(BuildModel(env_cfg, source, model.get()));
  const ObsLayout layout = MakeObsLayout(*model);
  if (ckpt_policy) {
    const std::string mismatch = agent::LayoutMismatch(ckpt_policy->checkpoint().layout(), layout);
    if (!mismatch.empty()) {
      RaiseType(PyExc_ValueError, "the policy does not fit this env's observation: " + mismatch);
    }
  }

  eval::BenchRunOptions run;
  run.episodes = episodes;
  run.set = set;
  run.seed = seed;
  run.scenarios = scenarios;
  run.humans = humans;
  run.num_envs = num_envs;
  run.records = records;
  run.label = label.empty() ? run_variant : label;
  run.variant = run_variant;

  // The policy is called with the GIL held; the envs step without it.
  std::exception_ptr failure;
  int64_t batch = 0;
  auto act = [&](const float* obs, int n, int dim, Action* actions) -> Status {
    py::gil_scoped_acquire gil;
    try {
      py::array_t<float> o({py::ssize_t(n), py::ssize_t(dim)});
      std::copy(obs, obs + size_t(n) * dim, o.mutable_data());
      py::object r = policy(o);
      auto a = FloatRows<double>(r, "the policy's actions", n, 2, false, nullptr);
      const double* p = a.data();
      for (int i = 0; i < n; ++i) actions[i] = Action{p[2 * i], p[2 * i + 1]};
      ++batch;
      return Status::Ok();
    } catch (...) {
      failure = std::current_exception();
      return Status::Internal("the policy raised at batch " + std::to_string(batch));
    }
  };
  eval::BenchRun result;
  Status st;
  {
    py::gil_scoped_release release;
    st = eval::PlayBenchmark(model, run, act, &result);
  }
  if (failure) std::rethrow_exception(failure);
  Check(st);
  const eval::AggregateResult res = result.agg.Compute();
  const std::string table = eval::BenchTableMarkdown(result, res);
  if (!out_dir.empty()) Check(eval::WriteBenchFiles(out_dir, result.agg, res, table));
  return py::make_tuple(eval::AggregateJson(res), table);
}

py::dict LayoutDict(const ObsLayout& l) {
  py::dict d;
  d["size"] = l.size;
  d["num_beams"] = l.num_beams;
  d["max_humans"] = l.max_humans;
  d["class_capacity"] = l.class_capacity;
  d["human_dim"] = l.human_dim;
  d["scan_offset"] = l.scan_offset;
  d["humans_offset"] = l.humans_offset;
  d["mask_offset"] = l.mask_offset;
  d["robot_offset"] = l.robot_offset;
  d["robot_dim"] = ObsLayout::kRobotDim;
  return d;
}

// Per-entry bounds of an observation: scan [0, range_max], mask, one-hot
// and time [0, 1], the rest unbounded.
py::tuple ObsBounds(const Model& m, const ObsLayout& l) {
  const float inf = std::numeric_limits<float>::infinity();
  py::array_t<float> lo(l.size), hi(l.size);
  float* a = lo.mutable_data();
  float* b = hi.mutable_data();
  for (int k = 0; k < l.size; ++k) a[k] = -inf, b[k] = inf;
  for (int k = 0; k < l.num_beams; ++k) {
    a[l.scan_offset + k] = 0.0f;
    b[l.scan_offset + k] = static_cast<float>(m.lidar.range_max_m);
  }
  for (int h = 0; h < l.max_humans; ++h) {
    a[l.mask_offset + h] = 0.0f, b[l.mask_offset + h] = 1.0f;
    for (int c = 0; c < l.class_capacity; ++c) {
      const int k = l.humans_offset + h * l.human_dim + ObsLayout::kHumanContinuous + c;
      a[k] = 0.0f, b[k] = 1.0f;
    }
  }
  a[l.robot_offset + 9] = 0.0f, b[l.robot_offset + 9] = 1.0f;
  return py::make_tuple(lo, hi);
}

py::tuple ActionBounds(const config::RobotConfig& r) {
  const agent::ActionBox box = agent::ActionBoxFrom(r);
  py::array_t<float> lo(2), hi(2);
  lo.mutable_data()[0] = static_cast<float>(box.v_min_mps);
  lo.mutable_data()[1] = static_cast<float>(box.w_min_radps);
  hi.mutable_data()[0] = static_cast<float>(box.v_max_mps);
  hi.mutable_data()[1] = static_cast<float>(box.w_max_radps);
  return py::make_tuple(lo, hi);
}

}  // namespace
}  // namespace python
}  // namespace navsafe

PYBIND11_MODULE(_navsafe, m) {
  using navsafe::python::PyPolicy;
  using navsafe::python::PyVecEnv;
  m.doc() = "navsafe's C++ core (use the navsafe package, not this module)";

  py::class_<PyVecEnv>(m, "_VecEnv")
      .def(py::init<const std::string&, const std::string&, int, uint64_t, int, const std::string&,
                    bool, int>(),
           py::arg("env_files"), py::arg("variant"), py::arg("num_envs"), py::arg("seed"),
           py::arg("num_humans"), py::arg("benchmark"), py::arg("copy"), py::arg("threads") = 1)
      .def("reset", &PyVecEnv::Reset, py::arg("seed") = py::none(),
           py::arg("num_humans") = py::none())
      .def("step", &PyVecEnv::Step, py::arg("actions"))
      .def("set_num_humans", &PyVecEnv::SetNumHumans, py::arg("num_humans"))
      .def_property_readonly("num_envs", &PyVecEnv::num_envs)
      .def_property_readonly("obs_dim", &PyVecEnv::obs_dim)
      .def_property_readonly("seed", &PyVecEnv::seed)
      .def_property_readonly(
          "layout", [](const PyVecEnv& e) { return navsafe::python::LayoutDict(e.layout()); })
      .def_property_readonly(
          "obs_bounds",
          [](const PyVecEnv& e) { return navsafe::python::ObsBounds(e.model(), e.layout()); })
      .def_property_readonly(
          "action_bounds",
          [](const PyVecEnv& e) { return navsafe::python::ActionBounds(e.model().cfg.robot()); })
      .def_property_readonly("profile", [](const PyVecEnv& e) { return e.model().cfg.profile(); });

#ifdef NAVSAFE_PY_WITH_DDS
  using navsafe::python::PyRemoteEnv;
  py::class_<PyRemoteEnv>(m, "_RemoteEnv")
      .def(py::init<const std::string&, const std::string&, int, uint64_t,
                    const std::vector<std::string>&, int, const std::string&, const std::string&,
                    const std::string&, bool, const std::string&, double, double>(),
           py::arg("env_files"), py::arg("variant"), py::arg("num_envs"), py::arg("seed"),
           py::arg("server_ids"), py::arg("num_servers"), py::arg("domain"), py::arg("partition"),
           py::arg("transport"), py::arg("shm"), py::arg("seeding"), py::arg("discovery_timeout_s"),
           py::arg("step_timeout_s"))
      .def("reset", &PyRemoteEnv::Reset, py::arg("seed") = py::none(),
           py::arg("num_humans") = py::none())
      .def("step", &PyRemoteEnv::Step, py::arg("actions"))
      .def("set_num_humans", &PyRemoteEnv::SetNumHumans, py::arg("num_humans"))
      .def("close", &PyRemoteEnv::Close)
      .def_property_readonly("servers", &PyRemoteEnv::Servers)
      .def_property_readonly("stats", &PyRemoteEnv::Stats)
      .def_property_readonly("num_envs", &PyRemoteEnv::num_envs)
      .def_property_readonly("obs_dim", &PyRemoteEnv::obs_dim)
      .def_property_readonly("seed", &PyRemoteEnv::seed)
      .def_property_readonly(
          "layout", [](const PyRemoteEnv& e) { return navsafe::python::LayoutDict(e.layout()); })
      .def_property_readonly(
          "obs_bounds",
          [](const PyRemoteEnv& e) { return navsafe::python::ObsBounds(e.model(), e.layout()); })
      .def_property_readonly(
          "action_bounds",
          [](const PyRemoteEnv& e) { return navsafe::python::ActionBounds(e.model().cfg.robot()); })
      .def_property_readonly("profile",
                             [](const PyRemoteEnv& e) { return e.model().cfg.profile(); });
  m.attr("HAVE_DDS") = true;
#else
  m.attr("HAVE_DDS") = false;
#endif

  py::class_<PyPolicy>(m, "Policy",
                       "A checkpoint's deterministic policy: policy(obs[n, obs_dim] float32) -> "
                       "actions[n, 2] float64 (v m/s, w rad/s).")
      .def_static("load", &PyPolicy::Load, py::arg("path"), py::arg("action") = "mean",
                  "Loads a checkpoint (action: 'mean' = the clipped mean, SPEC §8; 'expected' "
                  "= E[clip(u)])")
      .def("__call__", &PyPolicy::Call, py::arg("obs"))
      .def_property_readonly("obs_dim", &PyPolicy::obs_dim)
      .def_property_readonly("variant", &PyPolicy::variant)
      .def_property_readonly("path", &PyPolicy::path)
      .def_property_readonly(
          "action_low",
          [](const PyPolicy& p) { return py::make_tuple(p.box().v_min_mps, p.box().w_min_radps); })
      .def_property_readonly(
          "action_high",
          [](const PyPolicy& p) { return py::make_tuple(p.box().v_max_mps, p.box().w_max_radps); })
      .def("__repr__", [](const PyPolicy& p) {
        return "navsafe.Policy(path='" + p.path() + "', variant='" + p.variant() + "')";
      });

  m.def("_evaluate", &navsafe::python::Evaluate, py::arg("policy"), py::arg("set"),
        py::arg("episodes"), py::arg("seed"), py::arg("out_dir"), py::arg("env_files"),
        py::arg("variant"), py::arg("overlays"), py::arg("label"), py::arg("humans"),
        py::arg("num_envs"), py::arg("scenarios"), py::arg("records"));
  m.attr("OUTCOMES") =
      py::make_tuple("running", "success", "collision", "timeout", "error", "aborted");
}
