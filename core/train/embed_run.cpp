// The embedding job of `stun embed`, `stun demo`, `stun experiment` and the
// GUI: every model over a dataset's queries, then its database block by
// block, each block ranked as it comes (RankingStream) and kept in memory
// (embed_run) or written to the run file (embed_run_to_file).

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>

#include "core/dist/world.h"
#include "core/eval/ranking_stream.h"
#include "core/io/run_file_rows.h"
#include "core/io/run_file_stream.h"
#include "core/retrieval/pooled_run.h"
#include "core/train/embed.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;

ModelSpec parse_model_spec(const std::string& value) {
  const auto eq = value.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == value.size()) {
    throw StunError("--model '" + value + "': expected NAME=CKPT or NAME=CKPT:mls");
  }
  ModelSpec spec;
  spec.name = value.substr(0, eq);
  std::string file = value.substr(eq + 1);
  const std::string suffix = ":mls";
  if (file.size() > suffix.size() &&
      file.compare(file.size() - suffix.size(), suffix.size(), suffix) == 0) {
    spec.mls = true;
    file.resize(file.size() - suffix.size());
  }
  spec.file = file;
  return spec;
}

namespace {

[[noreturn]] void throw_pooled_refused() {
  throw StunError(
      "a dataset pooled from several cities (MSLS) is embedded in one process: its "
      "cities are ranked one by one; drop --nproc / the job's WORLD_SIZE, or embed "
      "one city's folder per job");
}

// Descriptor bytes per database block when the options leave it open:
// 64 MiB, about 4,000 rows of a 2,048-dimensional mean and variance.
constexpr int64_t kBlockBytes = int64_t(64) << 20;

// A model file and the methods it gives: one file is embedded once, and
// ranked by L2 and (for :mls) by MLS.
struct ModelGroup {
  LoadedModel model;
  std::vector<size_t> methods;  // indices into the model list
};

// Where the methods go. In memory: whole records. Into a run file: the
// arrays are written as they come, and the records keep what viewers read
// (the query variances and the retrieval), as the GUI opens a run.
class MethodSink {
 public:
  // `discard`: keep no arrays (a rank other than 0 of a data-parallel
  // embedding: rank 0 stores every block).
  MethodSink(RunFileStream* file, int64_t ndb, bool discard = false)
      : file_(file), ndb_(ndb), discard_(discard) {}

  void add(MethodRecord m, int64_t k) {
    if (file_) {
      ids_.push_back(file_->add_method(m, k));
    } else if (!discard_) {
      m.db_mu = MatrixF(ndb_, m.dim);
      m.db_sigma_sq = MatrixF(m.sigma_dim > 0 ? ndb_ : 0, m.sigma_dim);
    }
    methods.push_back(std::move(m));
  }
  void queries(size_t i, const Embeddings& q) {
    MethodRecord& m = methods[i];
    if (file_)
      file_->write_queries(ids_[i], q.mu, q.sigma_sq);
    else
      m.q_mu = q.mu;
    m.q_sigma_sq = q.sigma_sq;
  }
  void database(size_t i, int64_t first, const Embeddings& b) {
    if (discard_) return;
    if (file_) {
      file_->write_database(ids_[i], b.mu, b.sigma_sq);
      return;
    }
    MethodRecord& m = methods[i];
    std::memcpy(m.db_mu.row(first), b.mu.data.data(), b.mu.data.size() * sizeof(float));
    if (m.sigma_dim > 0) {
      std::memcpy(m.db_sigma_sq.row(first), b.sigma_sq.data.data(),
                  b.sigma_sq.data.size() * sizeof(float));
    }
  }
  void retrieval(size_t i, Retrieval r) {
    if (file_) file_->write_retrieval(ids_[i], r);
    methods[i].retrieval = std::move(r);
  }

  std::vector<MethodRecord> methods;

 private:
  RunFileStream* file_;
  std::vector<int> ids_;  // the stream's number of each method
  int64_t ndb_;
  bool discard_;
};

// Rows of a database block of a method with D + Ds values per row.
int64_t block_rows_for(int64_t values_per_row, const EmbedRunOptions& opt) {
  return opt.block_rows > 0 ? opt.block_rows
                            : std::max<int64_t>(1, kBlockBytes / (4 * values_per_row));
}

// A model's output for rows first.. of `what`: finite, variances not
// negative; otherwise the weights themselves are damaged.
void check_output(const Embeddings& e, int64_t first, const fs::path& file,
                  const std::string& what) {
  auto fail = [&](const std::string& part, int64_t i, int64_t cols, const std::string& why) {
    throw StunError(file.string() + ": the model's output is unusable (damaged weights?): " + what +
                    " " + part + ": value at row " + std::to_string(first + i / cols) +
                    ", column " + std::to_string(i % cols) + " is " + why);
  };
  for (size_t i = 0; i < e.mu.data.size(); ++i) {
    const float v = e.mu.data[i];
    if (!std::isfinite(v))
      fail("descriptors", int64_t(i), e.mu.cols, std::isnan(v) ? "NaN" : "infinite");
  }
  for (size_t i = 0; i < e.sigma_sq.data.size(); ++i) {
    const float v = e.sigma_sq.data[i];
    if (!std::isfinite(v))
      fail("variances", int64_t(i), e.sigma_sq.cols, std::isnan(v) ? "NaN" : "infinite");
    if (v < 0) fail("variances", int64_t(i), e.sigma_sq.cols, "negative");
  }
}

// The per-epoch curves a checkpoint's sidecar records. A best.pt's sidecar
// holds the curves up to its epoch; the run's whole history is in last.pt's
// sidecar beside it.
std::optional<TrainingCurves> sidecar_curves(const std::string& name, const fs::path& file,
                                             const ModelInfo& info) {
  nlohmann::ordered_json side = info.sidecar;
  const fs::path last_side = sidecar_path(file.parent_path() / "last.pt");
  if (file.filename() == "best.pt" && fs::exists(last_side)) {
    try {
      side = parse_sidecar(read_text_file(last_side));
    } catch (const std::exception&) {
      side = info.sidecar;  // unreadable: keep the checkpoint's own
    }
  }
  const auto curves = side.find("curves");
  if (curves == side.end() || !curves->is_object()) return std::nullopt;
  TrainingCurves tc;
  tc.name = name;
  for (const auto& [key, values] : curves->items()) {
    if (!values.is_array()) continue;
    std::vector<double> v;
    for (const auto& x : values) {
      if (x.is_number())
        v.push_back(x.get<double>());
      else if (x.is_null())  // an epoch without a value (EpochCurves::from_json)
        v.push_back(std::numeric_limits<double>::quiet_NaN());
    }
    if (v.size() == values.size()) tc.series.emplace_back(key, std::move(v));
  }
  if (tc.series.empty()) return std::nullopt;
  return tc;
}

// The method record of models[i] before its arrays: kind, backbone, loss,
// checkpoint, input size, warning and shapes.
MethodRecord method_meta(const ModelSpec& spec, const ModelInfo& info, const Embedder& embedder) {
  MethodRecord m;
  m.name = spec.name;
  m.kind = info.kind;
  m.backbone = info.source == "TorchScript" ? "torchscript" : to_string(info.net.arch);
  m.loss = info.loss;
  m.checkpoint = fs::absolute(spec.file).string();
  m.input_size = info.input_size;
  if (spec.mls) m.notes = "ranked by the mutual likelihood score; dists = -MLS";
  const auto warning = info.sidecar.find("warning");
  if (warning != info.sidecar.end() && warning->is_string())
    m.warning = warning->get<std::string>();
  m.dim = embedder.dim();
  m.sigma_dim = embedder.sigma_dim();
  return m;
}

// Loads each model file once, checks the :mls requests and tells opt.on_model.
std::vector<ModelGroup> load_groups(const std::vector<ModelSpec>& models,
                                    const EmbedRunOptions& opt, std::vector<ModelInfo>& infos) {
  std::vector<ModelGroup> groups;
  infos.assign(models.size(), ModelInfo());
  for (size_t i = 0; i < models.size(); ++i) {
    const ModelSpec& spec = models[i];
    for (size_t j = 0; j < i; ++j) {
      if (models[j].name == spec.name)
        throw StunError("the method name '" + spec.name + "' is used twice");
    }
    auto g = std::find_if(groups.begin(), groups.end(), [&](const ModelGroup& x) {
      return models[x.methods.front()].file == spec.file;
    });
    if (g == groups.end()) {
      ModelGroup fresh;
      fresh.model =
          load_model(spec.file, opt.input_size_override > 0 ? opt.input_size_override : 200);
      if (opt.input_size_override > 0) fresh.model.info.input_size = opt.input_size_override;
      groups.push_back(std::move(fresh));
      g = groups.end() - 1;
    }
    ModelInfo info = g->model.info;
    if (spec.mls) {
      if (info.sigma_dim != info.dim) {
        throw StunError(spec.file.string() +
                        ": MLS ranking (:mls) needs a variance per dimension (a PFE model); " +
                        "this model has Ds = " + std::to_string(info.sigma_dim));
      }
      info.kind = "pfe_mls";
    }
    if (opt.on_model) opt.on_model(spec, info);
    infos[i] = info;
    g->methods.push_back(i);
  }
  return groups;
}

// The checks of an embedding request before any model is loaded.
void check_embed_request(const PlaceDataset& dataset, const std::vector<ModelSpec>& models,
                         const EmbedRunOptions& opt) {
  if (models.empty()) throw StunError("embed: no model given");
  validate_dataset(dataset, dataset.name.empty() ? "dataset" : dataset.name);
  if (opt.k < 1) throw StunError("embed: the retrieval depth K must be at least 1");
}

// The run before its methods: the dataset, and the radius and positives
// (computed, or those of `base`, with its dates and tool).
RunFile run_without_methods(const PlaceDataset& dataset, const EmbedRunOptions& opt,
                            const std::optional<Partition>& partition, const RunFile* base,
                            const JobContext& ctx) {
  RunFile run;
  run.dataset = dataset;
  if (base) {
    run.radius_m = base->radius_m;
    run.positives = base->positives;
    run.created = base->created;
    run.tool = base->tool;
  } else {
    run.radius_m = opt.radius_m > 0 ? opt.radius_m : dataset.stun_radius();
    run.positives = partitioned_positives(dataset, partition, run.radius_m, ctx);
  }
  return run;
}

// Each group's embedder (MC Dropout: with opt.mc_passes passes) and its
// progress label, in the groups' order.
std::vector<Embedder> group_embedders(const std::vector<ModelGroup>& groups,
                                      const std::vector<ModelSpec>& models,
                                      const EmbedRunOptions& opt,
                                      std::vector<std::string>& labels) {
  std::vector<Embedder> embedders;
  for (const ModelGroup& g : groups) {
    const ModelSpec& first = models[g.methods.front()];
    Embedder embedder(g.model);
    std::string label = first.name;
    if (g.model.info.kind == "mc_dropout") {
      embedder.set_passes(opt.mc_passes);
      label += " (" + std::to_string(opt.mc_passes) + " passes)";
    }
    embedders.push_back(embedder);
    labels.push_back(label);
  }
  return embedders;
}

// Every method's record, before any array, so the file lists them in the
// order given: models[i] is method i of the sink, as of the file.
void add_method_records(MethodSink& sink, const std::vector<ModelGroup>& groups,
                        const std::vector<ModelSpec>& models, const std::vector<ModelInfo>& infos,
                        const std::vector<Embedder>& embedders, int64_t k) {
  std::vector<size_t> group_of(models.size());
  for (size_t gi = 0; gi < groups.size(); ++gi)
    for (size_t i : groups[gi].methods) group_of[i] = gi;
  for (size_t i = 0; i < models.size(); ++i)
    sink.add(method_meta(models[i], infos[i], embedders[group_of[i]]), k);
}

// What every model group's embedding shares.
struct EmbedJob {
  const PlaceDataset& dataset;
  const std::vector<ModelSpec>& models;
  const EmbedRunOptions& opt;
  const std::optional<Partition>& partition;  // set for a run pooled from cities
  int64_t k;                                  // opt.k, at most the database's size
  MethodSink& sink;
  const JobContext& ctx;
};

// One model group (a model file and its methods) being embedded: its
// queries, then its database block by block, then each method's ranking.
struct GroupEmbedding {
  const EmbedJob& job;
  const ModelGroup& g;
  Embedder& embedder;
  const std::string& label;
  const fs::path& model_file;
  bool mc;  // MC Dropout: its passes are seeded per split
  EmbedOptions eo;
};

// The group's queries, whole, checked: every database block is ranked
// against them. MC Dropout's passes are seeded per split, so they do not
// depend on the order the splits are embedded in.
Embeddings embed_queries(const GroupEmbedding& e) {
  if (e.mc) torch::manual_seed(2);
  Embeddings q = embed_images_shared(e.embedder, e.job.dataset.q_root, e.job.dataset.q_images, e.eo,
                                     e.label + " queries", e.job.ctx);
  check_output(q, 0, e.model_file, e.label + " query");
  return q;
}

// The queries stored for each method of the group, and each method's
// ranking of the database blocks to come (L2, or MLS for :mls).
std::vector<RankingStream> query_rankers(const GroupEmbedding& e, const Embeddings& q) {
  std::vector<RankingStream> rankers;
  rankers.reserve(e.g.methods.size());
  for (size_t i : e.g.methods) {
    e.job.sink.queries(i, q);
    rankers.emplace_back(q.mu, q.sigma_sq,
                         e.job.models[i].mls ? RankingScore::kMls : RankingScore::kL2, e.job.k);
  }
  return rankers;
}

// Embeddings from a [rows, cols] float tensor.
MatrixF matrix_of(const torch::Tensor& t, int64_t cols) {
  MatrixF m(t.size(0), cols);
  if (t.numel() > 0)
    std::memcpy(m.data.data(), t.contiguous().data_ptr<float>(), size_t(t.numel()) * sizeof(float));
  return m;
}

torch::Tensor tensor_of(const MatrixF& m) {
  return torch::from_blob(const_cast<float*>(m.data.data()), {m.rows, m.cols}, torch::kFloat);
}

// The database across the ranks of a data-parallel job: in round k rank r
// embeds block k N + r (the blocks one process embeds, each from a batch
// boundary) and ranks it against every query; rank 0 receives the round's
// blocks and stores them in order. The rankings are merged afterwards
// (merge_rankings).
void embed_database_shared(const GroupEmbedding& e, std::vector<RankingStream>& rankers) {
  World& world = World::get();
  const EmbedJob& job = e.job;
  const auto& names = job.dataset.db_images;
  const int64_t ndb = int64_t(names.size());
  const int64_t batch = std::max<int64_t>(1, e.eo.batch);
  const int64_t rows = block_rows_for(e.embedder.dim() + e.embedder.sigma_dim(), job.opt);
  const int64_t block = std::max(batch, rows / batch * batch);
  const int64_t blocks = (ndb + block - 1) / block;
  const int n = world.size();
  JobContext quiet;
  quiet.stop = job.ctx.stop;
  const std::string stage = e.label + " database";
  for (int64_t round = 0; round * n < blocks; ++round) {
    job.ctx.report(stage, double(std::min(ndb, round * n * block)), double(ndb));
    const int64_t b = round * n + world.rank();
    const int64_t first = std::min(ndb, b * block), last = std::min(ndb, first + block);
    Embeddings mine;
    mine.mu = MatrixF(0, e.embedder.dim());
    mine.sigma_sq = MatrixF(0, e.embedder.sigma_dim());
    if (first < last) {
      // MC Dropout's passes are seeded per block here (one process seeds
      // once for the whole database).
      if (e.mc) torch::manual_seed(uint64_t(1000003 * b + 1));
      mine = embed_images(e.embedder, job.dataset.db_root,
                          std::vector<std::string>(names.begin() + first, names.begin() + last),
                          e.eo, stage, quiet);
      check_output(mine, first, e.model_file, stage);
      for (size_t r = 0; r < e.g.methods.size(); ++r)
        rankers[r].add_at(first, mine.mu, mine.sigma_sq, job.ctx);
    }
    std::vector<int64_t> counts;
    const torch::Tensor mu = world.gather_rows(tensor_of(mine.mu), 0, stage, &counts);
    torch::Tensor sigma;
    if (e.embedder.sigma_dim() > 0) sigma = world.gather_rows(tensor_of(mine.sigma_sq), 0, stage);
    if (!world.is_main()) continue;
    int64_t offset = 0;
    for (int r = 0; r < n; ++r) {
      const int64_t count = counts[size_t(r)];
      if (count == 0) continue;
      Embeddings part;
      part.mu = matrix_of(mu.narrow(0, offset, count), e.embedder.dim());
      part.sigma_sq = e.embedder.sigma_dim() > 0
                          ? matrix_of(sigma.narrow(0, offset, count), e.embedder.sigma_dim())
                          : MatrixF(0, 0);
      for (size_t i : e.g.methods) job.sink.database(i, (round * n + r) * block, part);
      offset += count;
    }
  }
  job.ctx.report(stage, double(ndb), double(ndb));
}

// Each method's ranking over every rank's blocks, on rank 0: the ranks'
// K best merged exactly (what one stream over the whole database gives).
// `queries`: the number of queries every stream ranks.
void merge_rankings(std::vector<RankingStream>& rankers, int64_t queries, const std::string& what) {
  World& world = World::get();
  for (RankingStream& ranker : rankers) {
    RankingStream::Kept mine = ranker.kept();
    std::vector<int64_t> counts;
    const torch::Tensor d = world.gather_rows(
        torch::from_blob(mine.dists.data(), {int64_t(mine.dists.size())}, torch::kDouble), 0, what,
        &counts);
    const torch::Tensor i = world.gather_rows(
        torch::from_blob(mine.rows.data(), {int64_t(mine.rows.size())}, torch::kInt64), 0, what);
    const torch::Tensor seen =
        world.gather_rows(torch::full({1}, mine.rows_seen, torch::kInt64), 0, what);
    if (!world.is_main()) continue;
    int64_t offset = counts[0];
    for (int r = 1; r < world.size(); ++r) {
      const int64_t count = counts[size_t(r)];
      RankingStream::Kept other;
      other.rows_seen = seen[r].item<int64_t>();
      other.kept = queries > 0 ? count / queries : 0;
      other.dists.assign(d.data_ptr<double>() + offset, d.data_ptr<double>() + offset + count);
      other.rows.assign(i.data_ptr<int64_t>() + offset, i.data_ptr<int64_t>() + offset + count);
      offset += count;
      ranker.merge(other);
    }
  }
}

// The database a block at a time: each block checked, stored for every
// method of the group and added to its ranking.
void embed_database(const GroupEmbedding& e, std::vector<RankingStream>& rankers) {
  const EmbedJob& job = e.job;
  if (World::get().active()) {
    embed_database_shared(e, rankers);
    merge_rankings(rankers, job.dataset.num_queries(), e.label + ": merging the rankings");
    return;
  }
  const int64_t block = block_rows_for(e.embedder.dim() + e.embedder.sigma_dim(), job.opt);
  if (e.mc) torch::manual_seed(1);
  embed_images_in_blocks(
      e.embedder, job.dataset.db_root, job.dataset.db_images, e.eo, e.label + " database", block,
      [&](int64_t first, Embeddings&& b) {
        check_output(b, first, e.model_file, e.label + " database");
        for (size_t r = 0; r < e.g.methods.size(); ++r) {
          job.sink.database(e.g.methods[r], first, b);
          // A pooled run's L2 ranking is made per city (store_retrievals), not here.
          if (!job.partition || job.models[e.g.methods[r]].mls)
            rankers[r].add(b.mu, b.sigma_sq, job.ctx);
        }
      },
      job.ctx);
}

// Each method's retrieval into the sink. A pooled run ranks each query
// within its own city (MLS rankings span the run, as they always have).
void store_retrievals(const GroupEmbedding& e, std::vector<RankingStream>& rankers) {
  const EmbedJob& job = e.job;
  for (size_t r = 0; r < e.g.methods.size(); ++r) {
    const size_t i = e.g.methods[r];
    Retrieval ranking;
    if (job.partition && !job.models[i].mls) {
      KnnOptions ko;
      ko.k = job.opt.k;
      const MethodRecord& m = job.sink.methods[i];
      ranking = partitioned_knn(m.db_mu, m.q_mu, ko, job.partition, job.ctx);
    } else {
      ranking = rankers[r].result();
    }
    job.sink.retrieval(i, std::move(ranking));
  }
}

// The embedding options of a model group's model.
EmbedOptions inference_options(const EmbedRunOptions& opt, const ModelInfo& info) {
  EmbedOptions eo;
  eo.batch = opt.batch;
  eo.input_size = info.input_size;
  eo.channels_last = true;  // the model is loaded here for inference only
  return eo;
}

// Embeds and ranks model group `g` into the job's sink.
void embed_group(const EmbedJob& job, const ModelGroup& g, Embedder& embedder,
                 const std::string& label) {
  const GroupEmbedding e{job,
                         g,
                         embedder,
                         label,
                         job.models[g.methods.front()].file,
                         g.model.info.kind == "mc_dropout",
                         inference_options(job.opt, g.model.info)};
  const Embeddings q = embed_queries(e);
  std::vector<RankingStream> rankers = query_rankers(e, q);
  embed_database(e, rankers);
  if (World::get().is_main()) store_retrievals(e, rankers);  // rank 0 holds the merged ones
}

// The run's methods (those of `base` first) and training curves (those of
// `base`, then each model's sidecar curves).
void collect_methods_and_curves(RunFile& run, MethodSink& sink,
                                const std::vector<ModelSpec>& models,
                                const std::vector<ModelInfo>& infos, const RunFile* base) {
  if (base) {
    run.methods = base->methods;
    run.training = base->training;
    run.verification = base->verification;
  }
  for (MethodRecord& m : sink.methods) run.methods.push_back(std::move(m));
  for (size_t i = 0; i < models.size(); ++i) {
    auto tc = sidecar_curves(models[i].name, models[i].file, infos[i]);
    // Curves of a name the run has already are the run's.
    if (tc && std::none_of(run.training.begin(), run.training.end(),
                           [&](const TrainingCurves& t) { return t.name == tc->name; }))
      run.training.push_back(std::move(*tc));
  }
}

// embed_run and embed_run_to_file: `file` null keeps everything in memory.
// With `base` (the run file `file` read without descriptors), its methods
// are copied into the new file first and the new ones added after them.
RunFile embed_into(const PlaceDataset& dataset, const std::vector<ModelSpec>& models,
                   const EmbedRunOptions& opt, const fs::path* file,
                   const std::function<void(const RunFile&)>& before_commit, const JobContext& ctx,
                   const RunFile* base = nullptr) {
  check_embed_request(dataset, models, opt);
  const std::optional<Partition> partition = partition_of(dataset);
  // In a data-parallel embedding rank 0 writes; the others embed their
  // blocks and keep nothing.
  const World& world = World::get();
  if (world.active() && partition) throw_pooled_refused();
  const bool writer = world.is_main();
  std::vector<ModelInfo> infos;
  std::vector<ModelGroup> groups = load_groups(models, opt, infos);

  RunFile run = run_without_methods(dataset, opt, partition, base, ctx);
  std::unique_ptr<RunFileStream> stream;
  if (file && writer) stream = std::make_unique<RunFileStream>(*file, run);
  if (base && stream) {
    copy_stored_methods(*stream, *base, *file, opt.block_rows, ctx);
    for (const VerificationRecord& v : base->verification) stream->write_verification(v);
  }
  const int64_t ndb = dataset.num_db();
  const int64_t k = std::min(opt.k, ndb);
  MethodSink sink(stream.get(), ndb, !writer);

  std::vector<std::string> labels;
  std::vector<Embedder> embedders = group_embedders(groups, models, opt, labels);
  add_method_records(sink, groups, models, infos, embedders, k);
  const EmbedJob job{dataset, models, opt, partition, k, sink, ctx};
  for (size_t gi = 0; gi < groups.size(); ++gi)
    embed_group(job, groups[gi], embedders[gi], labels[gi]);
  ctx.check_stop();
  collect_methods_and_curves(run, sink, models, infos, base);
  if (before_commit && writer) before_commit(run);
  if (stream) {
    ctx.check_stop();
    stream->commit(run.training);
  }
  return run;
}

}  // namespace

RunFile embed_run(const PlaceDataset& dataset, const std::vector<ModelSpec>& models,
                  const EmbedRunOptions& opt, const JobContext& ctx) {
  return embed_into(dataset, models, opt, nullptr, {}, ctx);
}

RunFile embed_run_to_file(const PlaceDataset& dataset, const std::vector<ModelSpec>& models,
                          const EmbedRunOptions& opt, const fs::path& out,
                          const std::function<void(const RunFile&)>& before_commit,
                          const JobContext& ctx) {
  if (partition_of(dataset)) {
    if (World::get().active()) throw_pooled_refused();
    // Ranked within each city: in memory, then written.
    RunFile run = embed_into(dataset, models, opt, nullptr, {}, ctx);
    if (before_commit) before_commit(run);
    write_run_file(out, run);
    return run;
  }
  return embed_into(dataset, models, opt, &out, before_commit, ctx);
}

RunFile add_methods_to_run_file(const fs::path& path, const RunFile& existing,
                                const std::vector<ModelSpec>& models, const EmbedRunOptions& opt,
                                const JobContext& ctx) {
  if (partition_of(existing.dataset))
    throw StunError(path.string() +
                    ": a run pooled from several cities; embed its MSLS folder with every "
                    "checkpoint instead (stun embed --data DIR --model NAME=CKPT ...)");
  for (const MethodRecord& m : existing.methods) {
    STUN_CHECK(!m.is_derived() && m.db_mu.empty() && m.q_mu.empty(),
               "add_methods_to_run_file: the run must be its file read without descriptors");
  }
  // Before any copying: a clash would only show once the run is copied.
  for (const ModelSpec& spec : models) {
    if (existing.find_method(spec.name))
      throw StunError(path.string() + ": method '" + spec.name +
                      "' appears twice (the run has a method of that name)");
  }
  return embed_into(existing.dataset, models, opt, &path, {}, ctx, &existing);
}

RunFile embed_places(const std::vector<std::pair<std::string, PlaceDataset>>& places,
                     const std::vector<ModelSpec>& models, const EmbedRunOptions& opt,
                     const JobContext& ctx) {
  if (places.empty()) throw StunError("embed: no dataset given");
  if (places.size() == 1 && places.front().first.empty()) {
    return embed_run(places.front().second, models, opt, ctx);
  }
  std::vector<std::pair<std::string, RunFile>> runs;
  for (const auto& [name, dataset] : places) {
    try {
      runs.emplace_back(name, embed_run(dataset, models, opt, ctx));
    } catch (const StunError& e) {
      throw StunError("city '" + name + "': " + e.what());
    }
  }
  return pool_runs(runs);
}

RunFile embed_places_to_file(const std::vector<std::pair<std::string, PlaceDataset>>& places,
                             const std::vector<ModelSpec>& models, const EmbedRunOptions& opt,
                             const fs::path& out,
                             const std::function<void(const RunFile&)>& before_commit,
                             const JobContext& ctx) {
  if (places.size() == 1 && places.front().first.empty()) {
    return embed_run_to_file(places.front().second, models, opt, out, before_commit, ctx);
  }
  if (World::get().active()) throw_pooled_refused();
  // The run is written only at the end: find a missing folder before the
  // embedding, not after it.
  const fs::path folder = out.has_parent_path() ? out.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    throw StunError(out.string() + ": folder '" + folder.string() + "' does not exist");
  RunFile run = embed_places(places, models, opt, ctx);
  if (before_commit) before_commit(run);
  ctx.check_stop();
  write_run_file(out, run);
  return run;
}

}  // namespace stun
