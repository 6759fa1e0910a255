#include "core/jobs/export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/eval/table.h"
#include "core/io/npy.h"
#include "core/io/place_dataset.h"
#include "core/jobs/figure_data.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/output_set.h"

namespace stun {
namespace fs = std::filesystem;

namespace {

const MethodRecord& method_of(const RunFile& run, const std::string& name) {
  const MethodRecord* m = run.find_method(name);
  if (!m) {
    std::string known;
    for (const auto& k : run.methods) known += (known.empty() ? "" : ", ") + k.name;
    throw StunError("no method '" + name + "' in the run (it has: " + known + ")");
  }
  return *m;
}

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

std::string key_of(const std::string& image) { return fs::path(image).stem().string(); }

}  // namespace

std::vector<fs::path> export_descriptors(const RunFile& run, const std::string& name,
                                         const fs::path& dir, const std::string& source,
                                         bool force) {
  const MethodRecord& m = method_of(run, name);
  if (m.is_derived())
    throw StunError("method '" + name + "' is derived from '" + m.base +
                    "' and has no descriptors of its own: export '" + m.base + "'");
  if (m.db_mu.empty() || m.q_mu.empty())
    throw StunError("method '" + name + "' has no descriptors loaded");
  OutputFolder folder(
      dir,
      {"stun export descriptors",
       source,
       {"database_descriptors.npy", "queries_descriptors.npy", "database_variances.npy",
        "queries_variances.npy", "database_utm.npy", "queries_utm.npy"}},
      force);
  folder.begin();
  std::vector<fs::path> files;
  auto put = [&](const char* file, const auto& matrix) {
    write_npy(dir / file, matrix);
    files.push_back(dir / file);
  };
  put("database_descriptors.npy", m.db_mu);
  put("queries_descriptors.npy", m.q_mu);
  if (m.db_sigma_sq.cols > 0) put("database_variances.npy", m.db_sigma_sq);
  if (m.q_sigma_sq.cols > 0) put("queries_variances.npy", m.q_sigma_sq);
  put("database_utm.npy", run.dataset.utm_db);
  put("queries_utm.npy", run.dataset.utm_q);
  folder.commit(files);
  return files;
}

PredictionFormat parse_prediction_format(const std::string& text) {
  if (text == "csv") return PredictionFormat::Csv;
  if (text == "txt") return PredictionFormat::Txt;
  if (text == "msls") return PredictionFormat::Msls;
  throw StunError("--format must be csv, txt or msls, got '" + text + "'");
}

void export_predictions(const RunFile& run, const std::string& name, const std::vector<double>& u,
                        PredictionFormat format, int64_t k, const fs::path& out) {
  const MethodRecord& m = method_of(run, name);
  const Retrieval& r = m.retrieval;
  const PlaceDataset& d = run.dataset;
  if (k <= 0) k = r.k();
  if (k > r.k())
    throw StunError("method '" + name + "' stores the top " + std::to_string(r.k()) +
                    " matches, fewer than the " + std::to_string(k) + " asked for");
  if (!u.empty() && int64_t(u.size()) != r.num_queries())
    throw StunError("the uncertainty has " + std::to_string(u.size()) + " values for " +
                    std::to_string(r.num_queries()) + " queries");
  for (const auto& names : {&d.db_images, &d.q_images})
    for (const std::string& n : *names)
      if (n.empty())
        throw StunError(
            "the run has no image names (it was made from positions alone), so its "
            "predictions cannot name images");
  std::ostringstream o;
  if (format == PredictionFormat::Csv) {
    o << "query,uncertainty";
    for (int64_t i = 1; i <= k; ++i)
      o << ",db_" << i << ",distance_" << i << ",metres_" << i << ",correct_" << i;
    o << "\n";
  }
  for (int64_t q = 0; q < r.num_queries(); ++q) {
    const std::string& qn = d.q_images[size_t(q)];
    if (format == PredictionFormat::Csv) {
      o << csv_field(qn) << "," << (u.empty() ? std::string() : number(u[size_t(q)]));
      for (int64_t i = 0; i < k; ++i) {
        const int64_t j = r.preds(q, i);
        const bool right = std::binary_search(run.positives.begin(q), run.positives.end(q), j);
        o << "," << csv_field(d.db_images[size_t(j)]) << "," << number(r.dists(q, i)) << ","
          << number(metres_between(d, q, j)) << "," << (right ? 1 : 0);
      }
    } else if (format == PredictionFormat::Txt) {
      o << shown(dataset_image_path(d.q_root, qn).string());
      for (int64_t i = 0; i < k; ++i)
        o << " "
          << shown(dataset_image_path(d.db_root, d.db_images[size_t(r.preds(q, i))]).string());
    } else {
      o << shown(key_of(qn));
      for (int64_t i = 0; i < k; ++i) o << " " << shown(key_of(d.db_images[size_t(r.preds(q, i))]));
    }
    o << "\n";
  }
  write_text_atomically(out, o.str());
}

}  // namespace stun
