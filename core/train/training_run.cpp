#include "core/train/training_run.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <limits>
#include <mutex>
#include <thread>

#include "core/dist/world.h"
#include "core/eval/histogram_spread.h"
#include "core/model/device.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/json_text.h"
#include "core/util/text.h"
#include "core/util/threads.h"

namespace stun {
namespace fs = std::filesystem;

void EpochCurves::add(const std::vector<std::pair<std::string, double>>& row) {
  for (const auto& [name, v] : row) {
    const bool known = std::any_of(series_.begin(), series_.end(),
                                   [&, &name = name](const auto& s) { return s.first == name; });
    if (!known)
      series_.emplace_back(name,
                           std::vector<double>(rows_, std::numeric_limits<double>::quiet_NaN()));
  }
  STUN_CHECK_EQ(row.size(), series_.size(), "EpochCurves: a row with other series");
  for (auto& [name, values] : series_) {
    const auto it = std::find_if(row.begin(), row.end(),
                                 [&, &name = name](const auto& c) { return c.first == name; });
    STUN_CHECK(it != row.end(), "EpochCurves: a row without series '" + name + "'");
    values.push_back(it->second);
  }
  ++rows_;
}

double EpochCurves::at_or(const std::string& name, size_t i, double fallback) const {
  for (const auto& [n, v] : series_) {
    if (n == name && i < v.size()) return v[i];
  }
  return fallback;
}

double EpochCurves::at(const std::string& name, size_t i) const {
  for (const auto& [n, v] : series_) {
    if (n == name && i < v.size()) return v[i];
  }
  throw StunError("training curves have no '" + name + "' at epoch row " + std::to_string(i));
}

nlohmann::ordered_json EpochCurves::to_json() const {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const auto& [name, v] : series_) j[name] = v;
  return j;
}

EpochCurves EpochCurves::from_json(const nlohmann::ordered_json& j, const std::string& what) {
  EpochCurves c;
  if (!j.is_object()) throw StunError(what + ": training curves are not a JSON object");
  size_t n = 0;
  bool first = true;
  for (const auto& item : j.items()) {
    if (!item.value().is_array())
      throw StunError(what + ": curve '" + item.key() + "' is not an array");
    std::vector<double> v;
    for (const auto& x : item.value()) {
      // JSON has no NaN: an epoch without a value (a series that began
      // later, a metric that could not be computed) is written as null.
      if (x.is_null()) {
        v.push_back(std::numeric_limits<double>::quiet_NaN());
        continue;
      }
      if (!x.is_number()) throw StunError(what + ": curve '" + item.key() + "' holds a non-number");
      v.push_back(x.get<double>());
    }
    if (!first && v.size() != n)
      throw StunError(what + ": curve '" + item.key() + "' has " + std::to_string(v.size()) +
                      " values, the others " + std::to_string(n));
    n = v.size();
    first = false;
    c.series_.emplace_back(item.key(), std::move(v));
  }
  c.rows_ = n;
  return c;
}

TrainingRun::TrainingRun(const fs::path& out_dir, const std::string& what)
    : dir_(out_dir), what_(what) {
  if (out_dir.empty()) throw StunError(what + ": an output folder is needed");
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw StunError(out_dir.string() + ": cannot create folder: " + ec.message());
  // A run killed while it wrote a checkpoint, its sidecar or the optimizer
  // state left ".NAME.tmp-PID-N" files: this run (fresh or --resume) removes
  // those of dead processes. Only rank 0 writes here, and only it knows
  // which of its processes are dead.
  if (!writes()) return;
  remove_stale_temporaries(out_dir);
  remove_stale_temporaries(out_dir / "candidates");
}

bool TrainingRun::writes() { return World::get().is_main(); }

nlohmann::ordered_json TrainingRun::with_job(nlohmann::ordered_json sidecar) {
  const World& world = World::get();
  sidecar["world_size"] = world.size();
  sidecar["dist_backend"] = world.active() ? world.config().backend : "none";
  return sidecar;
}

LoadedModel TrainingRun::load_last() const {
  if (!fs::exists(last())) throw StunError(last().string() + ": nothing to resume");
  LoadedModel m = load_model(last());
  trainable_net(m, last().string());
  if (m.info.sidecar.empty()) throw StunError(last().string() + ": has no sidecar to resume from");
  return m;
}

void TrainingRun::load_optimizer(torch::optim::Adam& optimizer) const {
  if (!fs::exists(optimizer_file())) return;
  try {
    torch::load(optimizer, optimizer_file().string(), compute_device());
  } catch (const c10::Error& e) {
    throw StunError(optimizer_file().string() + ": cannot read the optimizer state: " +
                    std::string(e.what_without_backtrace()).substr(0, 300));
  }
}

void TrainingRun::save_epoch(PlaceNet& net, const ModelInfo& info, torch::optim::Adam& optimizer,
                             const nlohmann::ordered_json& extra,
                             const nlohmann::ordered_json& resume_extra, bool improved,
                             const EpochCurves& curves) const {
  if (!writes()) return;
  nlohmann::ordered_json side = with_job(extra);
  side["curves"] = curves.to_json();
  if (improved) save_model(net, info, best(), side);
  for (const auto& [k, v] : resume_extra.items()) side[k] = v;
  write_files_atomically(
      {{optimizer_file(), serialize_to_bytes(optimizer_file(), [&](std::ostream& out) {
          torch::save(optimizer, out);
        })}});
  save_model(net, info, last(), side);
  write_text_atomically(dir_ / "curves.json", json_text(curves.to_json(), 2) + "\n");
}

void TrainingRun::save_job_costs(const nlohmann::ordered_json& costs) const {
  if (!writes()) return;
  write_text_atomically(dir_ / "distributed.json", json_text(costs, 2) + "\n");
}

fs::path TrainingRun::candidate(int epoch) const {
  char name[32];
  std::snprintf(name, sizeof name, "epoch_%03d.pt", epoch + 1);
  return dir_ / "candidates" / name;
}

void TrainingRun::save_candidate(PlaceNet& net, const ModelInfo& info, int epoch,
                                 const nlohmann::ordered_json& sidecar) const {
  if (!writes()) return;
  std::error_code ec;
  fs::create_directories(candidate(epoch).parent_path(), ec);
  if (ec) {
    throw StunError(candidate(epoch).parent_path().string() +
                    ": cannot create folder: " + ec.message());
  }
  save_model(net, info, candidate(epoch), with_job(sidecar));
}

void TrainingRun::promote_candidate(int epoch) const {
  if (!writes()) return;
  // Both files as one step, so best.pt never lacks its sidecar.
  write_files_atomically({{best(), read_text_file(candidate(epoch))},
                          {sidecar_path(best()), read_text_file(sidecar_path(candidate(epoch)))}});
}

void TrainingRun::drop_candidate(int epoch) const {
  if (!writes()) return;
  std::error_code ec;
  fs::remove(candidate(epoch), ec);
  fs::remove(sidecar_path(candidate(epoch)), ec);
  if (fs::is_empty(candidate(epoch).parent_path(), ec))
    fs::remove(candidate(epoch).parent_path(), ec);
}

void TrainingRun::save_partial(PlaceNet& net, const ModelInfo& info, torch::optim::Adam& optimizer,
                               nlohmann::ordered_json sidecar,
                               const nlohmann::ordered_json& partial) const {
  if (!writes()) return;
  sidecar = with_job(std::move(sidecar));
  sidecar["partial"] = partial;
  write_files_atomically(
      {{optimizer_file(), serialize_to_bytes(optimizer_file(), [&](std::ostream& out) {
          torch::save(optimizer, out);
        })}});
  save_model(net, info, last(), sidecar);
}

std::string format_loss(double loss) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", loss);
  return buf;
}

void check_training_split(const PlaceDataset& split, const std::string& role) {
  const std::string what =
      "the " + role + " split" + (split.name.empty() ? "" : " of '" + split.name + "'");
  validate_dataset(split, what);
  if (split.db_images.empty()) throw StunError(what + " has no database images");
  if (split.q_images.empty()) throw StunError(what + " has no queries");
}

std::vector<BadImage> check_split_images(PlaceDataset& split, bool drop, const std::string& stage,
                                         const JobContext& ctx) {
  struct Item {
    bool query;
    size_t index;
  };
  std::vector<Item> items;
  for (size_t i = 0; i < split.db_images.size(); ++i) items.push_back({false, i});
  for (size_t i = 0; i < split.q_images.size(); ++i) items.push_back({true, i});
  auto path_of = [&](const Item& it) {
    return it.query ? fs::path(split.q_root) / split.q_images[it.index]
                    : fs::path(split.db_root) / split.db_images[it.index];
  };
  std::vector<std::string> problems(items.size());
  std::atomic<size_t> next{0}, done{0};
  std::atomic<bool> stop{false};
  auto work = [&] {
    for (size_t k; !stop && (k = next++) < items.size();) {
      try {
        const cv::Mat img = read_image(path_of(items[k]));
        if (img.empty()) problems[k] = "decodes to an empty image";
      } catch (const StunError& e) {
        problems[k] = e.what();
      }
      ++done;
    }
  };
  std::vector<std::thread> workers;
  for (int t = 0; t < std::max(1, hardware_threads()); ++t) workers.emplace_back(work);
  std::exception_ptr error;
  try {
    while (done < items.size()) {
      ctx.check_stop();
      ctx.report(stage, double(done), double(items.size()));
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  } catch (...) {
    error = std::current_exception();
    stop = true;
  }
  for (auto& w : workers) w.join();
  if (error) std::rethrow_exception(error);
  ctx.report(stage, double(items.size()), double(items.size()));

  std::vector<BadImage> bad;
  std::vector<bool> bad_db(split.db_images.size()), bad_q(split.q_images.size());
  for (size_t k = 0; k < items.size(); ++k) {
    if (problems[k].empty()) continue;
    const std::string path = path_of(items[k]).string();
    // read_image's messages already name the path; keep only the problem.
    std::string problem = problems[k];
    if (problem.rfind(path + ": ", 0) == 0) problem = problem.substr(path.size() + 2);
    bad.push_back({path, problem});
    (items[k].query ? bad_q : bad_db)[items[k].index] = true;
  }
  if (drop && !bad.empty()) drop_images(split, bad_db, bad_q);
  return bad;
}

std::vector<BadImage> handle_bad_images(PlaceDataset& train, PlaceDataset& val, bool skip,
                                        const fs::path& out_dir, const JobContext& ctx) {
  std::vector<BadImage> bad = check_split_images(train, skip, "checking training images", ctx);
  for (BadImage& b : check_split_images(val, skip, "checking validation images", ctx))
    bad.push_back(std::move(b));
  if (bad.empty()) return bad;
  std::string list;
  for (size_t i = 0; i < bad.size() && i < 10; ++i)
    list += "\n  " + shown(bad[i].path) + ": " + shown(bad[i].problem);
  if (bad.size() > 10) list += "\n  ... and " + std::to_string(bad.size() - 10) + " more";
  if (!skip) {
    throw StunError(std::to_string(bad.size()) + " image" + (bad.size() == 1 ? " is" : "s are") +
                    " missing or cannot be decoded:" + list +
                    "\n(--skip-bad-images trains without them)");
  }
  std::string text;
  for (const BadImage& b : bad) text += shown(b.path) + "\t" + shown(b.problem) + "\n";
  if (TrainingRun::writes()) write_text_atomically(out_dir / "bad_images.txt", text);
  check_training_split(train, "training");
  check_training_split(val, "validation");
  return bad;
}

void assign_all_but_variance_head(PlaceNet& net, PlaceNet& source, const std::string& what) {
  auto is_head = [](const std::string& key) { return key.rfind("var_head", 0) == 0; };
  std::vector<std::pair<std::string, torch::Tensor>> state;
  for (const auto& p : source->named_parameters()) {
    if (!is_head(p.key())) state.emplace_back(p.key(), p.value());
  }
  for (const auto& b : source->named_buffers()) state.emplace_back(b.key(), b.value());
  for (const auto& p : net->named_parameters()) {
    if (is_head(p.key())) state.emplace_back(p.key(), p.value().detach().clone());
  }
  assign_state(net, state, what);
}

void load_pretrained(PlaceNet& net, const fs::path& pretrained, int input_size) {
  LoadedModel lm = load_model(pretrained, input_size);
  trainable_net(lm, pretrained.string());
  if (lm.info.net.arch != net->options().arch) {
    throw StunError(pretrained.string() + ": is a " + to_string(lm.info.net.arch) +
                    " but the preset trains a " + to_string(net->options().arch));
  }
  assign_all_but_variance_head(net, lm.net, pretrained.string());
}

PlaceNet initial_net(const PlaceNetOptions& options, uint64_t seed, const fs::path& pretrained,
                     int input_size) {
  torch::manual_seed(seed);
  PlaceNet net(options);
  if (!pretrained.empty()) load_pretrained(net, pretrained, input_size);
  net->to(compute_device());
  return net;
}

void set_learning_rate(torch::optim::Adam& optimizer, double lr) {
  for (auto& g : optimizer.param_groups())
    static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
}

}  // namespace stun
