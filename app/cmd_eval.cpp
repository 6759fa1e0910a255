// stun eval: metrics from a run file or from .npy descriptors.

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/derived_args.h"
#include "app/print_metrics.h"
#include "app/terminal.h"
#include "core/io/npy.h"
#include "core/io/structure_file.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/stun_pickle.h"
#include "core/torchio/numpy_pickle.h"
#include "core/util/error.h"
#include "core/util/text.h"

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

// stun eval's options, each field its default.
struct EvalArgs {
  std::string run;  // RUN: a run file or a result pickle; not given: descriptor input
  fs::path db_mu, q_mu, db_sigma_sq, q_sigma_sq, db_utm, q_utm, data;
  std::string name;     // when given; else external (descriptors) or stun (a pickle)
  double radius = 0.0;  // when given; else the run's, the structure file's or 10
  int64_t k = 0;        // at least the largest N value
  std::string n_values = "1,5,10";
  int bins = 10;
  std::string binning = "zoomed";
  std::string confidence = "rank";
  std::string reduction = "mean-sigma-sq";
  std::string methods;
  fs::path out, json;
  DerivedArgs derived;
  const CLI::App* cmd = nullptr;  // where they were parsed

  // Whether option `option` (without dashes) was given.
  bool has(const std::string& option) const { return given(*cmd, option); }
};

EvalOptions eval_options(const EvalArgs& a) {
  EvalOptions o;
  o.n_values = parse_int_list(a.n_values, "n-values");
  o.num_edges = a.bins + 1;
  o.binning = parse_binning(a.binning);
  o.reduction = parse_reduction(a.reduction);
  o.confidence = a.confidence == "value" ? ConfidenceKind::Value : ConfidenceKind::Rank;
  return o;
}

// The dataset for descriptor input: a structure file, or two UTM arrays.
PlaceDataset dataset_from_args(const EvalArgs& a) {
  if (a.has("data")) {
    if (a.has("db-utm") || a.has("q-utm")) {
      throw StunError("give either --data or --db-utm/--q-utm, not both");
    }
    return read_structure_file(a.data);
  }
  if (!a.has("db-utm") || !a.has("q-utm")) {
    throw StunError("positions are needed: --data STRUCT_FILE, or both --db-utm and --q-utm");
  }
  PlaceDataset d;
  d.name = "descriptors";
  d.utm_db = read_npy_f64(a.db_utm);
  d.utm_q = read_npy_f64(a.q_utm);
  for (auto [m, f] :
       {std::pair{&d.utm_db, a.db_utm.string()}, std::pair{&d.utm_q, a.q_utm.string()}}) {
    if (m->cols != 2) {
      throw StunError(f + ": UTM positions have shape " + m->shape() +
                      ", expected N x 2 (easting, northing)");
    }
  }
  d.db_images.assign(size_t(d.utm_db.rows), "");
  d.q_images.assign(size_t(d.utm_q.rows), "");
  return d;
}

// Reads an optional variance array (when `given`); a file's problems are
// reported by name.
MatrixF read_sigma(bool given, const fs::path& file, int64_t rows, const std::string& mu_file) {
  if (!given) return MatrixF();
  const std::string f = file.string();
  MatrixF s = read_npy_f32(file);
  if (s.rows != rows) {
    throw StunError(f + ": has " + std::to_string(s.rows) + " rows but " + mu_file + " has " +
                    std::to_string(rows));
  }
  require_finite(s, f);
  return s;
}

RunFile run_from_descriptors(const EvalArgs& a, const EvalOptions& eo, TerminalProgress& bar) {
  if (!a.has("db-mu") || !a.has("q-mu"))
    throw StunError("give a run file, or both --db-mu and --q-mu");
  const std::string db_file = a.db_mu.string(), q_file = a.q_mu.string();
  // Checked before any work: at Pittsburgh250k size the evaluation is a minute.
  // Query-only variances are what most evaluations have, and all the
  // per-query uncertainty needs; database variances alone give nothing.
  if (a.has("db-sigma-sq") && !a.has("q-sigma-sq"))
    throw StunError(
        "stun eval: --db-sigma-sq needs --q-sigma-sq (the per-query uncertainty and every "
        "calibration metric come from the query variances); give --q-sigma-sq too");
  PlaceDataset dataset = dataset_from_args(a);
  MethodDescriptors m;
  m.name = a.has("name") ? a.name : "external";
  m.db_mu = read_npy_f32(a.db_mu);
  m.q_mu = read_npy_f32(a.q_mu);
  if (m.db_mu.cols != m.q_mu.cols) {
    throw StunError(db_file + " has D = " + std::to_string(m.db_mu.cols) + " but " + q_file +
                    " has D = " + std::to_string(m.q_mu.cols));
  }
  const std::string pos_db = (a.has("data") ? a.data : a.db_utm).string(),
                    pos_q = (a.has("data") ? a.data : a.q_utm).string();
  if (m.db_mu.rows != dataset.num_db()) {
    throw StunError(db_file + " has " + std::to_string(m.db_mu.rows) + " rows but " + pos_db +
                    " has " + std::to_string(dataset.num_db()) + " database positions");
  }
  if (m.q_mu.rows != dataset.num_queries()) {
    throw StunError(q_file + " has " + std::to_string(m.q_mu.rows) + " rows but " + pos_q +
                    " has " + std::to_string(dataset.num_queries()) + " query positions");
  }
  require_finite(m.db_mu, db_file);
  require_finite(m.q_mu, q_file);
  m.db_sigma_sq = read_sigma(a.has("db-sigma-sq"), a.db_sigma_sq, m.db_mu.rows, db_file);
  m.q_sigma_sq = read_sigma(a.has("q-sigma-sq"), a.q_sigma_sq, m.q_mu.rows, q_file);
  const double radius = a.has("radius") ? a.radius : a.has("data") ? dataset.stun_radius() : 10.0;
  const int max_n = *std::max_element(eo.n_values.begin(), eo.n_values.end());
  const int64_t k = std::max<int64_t>(max_n, a.k);
  std::vector<MethodDescriptors> methods;
  methods.push_back(std::move(m));
  return build_run(dataset, std::move(methods), radius, k, bar.context());
}

int run_eval(const EvalArgs& a) {
  const EvalOptions eo = eval_options(a);
  TerminalProgress bar;
  RunFile run;
  const bool from_run = a.cmd->count("RUN") > 0;
  const bool from_pickle = from_run && looks_like_pickle(a.run);
  if (from_pickle) {
    // The released STUN evaluation's result pickle, with its structure file.
    if (!a.has("data"))
      throw StunError("stun eval: " + a.run +
                      " is a pickle; give its split's structure file with --data STRUCT.mat");
    StunPickleImport im;
    im.name = a.has("name") ? a.name : "stun";
    run = import_stun_pickle(a.run, a.data, "", "", im, bar.context());
    bar.finish();
    for (const auto& n : im.notes) std::cout << "note: " << shown(n) << "\n";
  } else if (from_run) {
    for (const char* opt :
         {"db-mu", "q-mu", "db-sigma-sq", "q-sigma-sq", "db-utm", "q-utm", "data", "name", "k"}) {
      if (a.has(opt))
        throw StunError(std::string("stun eval: --") + opt +
                        " is for descriptor input, not with a run file");
    }
    // The metrics need the retrieval, the positions and the query variances,
    // not the descriptors (several GB at Pittsburgh250k size); --out
    // rewrites the whole run, so then everything is read.
    run = read_run_file(a.run, a.has("out") ? RunReadOptions() : viewing_options());
  } else {
    run = run_from_descriptors(a, eo, bar);
  }
  add_derived(run, derived_options(*a.cmd, a.derived), std::cout);
  EvaluateRunOptions ro;
  ro.eval = eo;
  if (a.has("radius") && from_run) ro.radius_m = a.radius;
  if (a.has("methods")) ro.methods = split_list(a.methods);
  const nlohmann::ordered_json metrics =
      evaluate_and_print(std::cout, run, ro, bar.context(), [&] { bar.finish(); });
  if (a.has("out")) {
    write_run_file(a.out, run);
    std::cout << "run file: " << a.out.string() << "\n";
  }
  if (a.has("json")) {
    write_metrics_json(a.json, metrics);
    std::cout << "metrics JSON: " << a.json.string() << "\n";
  }
  return 0;
}

}  // namespace

Run define_eval(CLI::App& cmd) {
  describe(cmd,
           "Computes recall@N, mAP@N, AP, and for methods with variances ECE over STUN's zoomed\n"
           "uncertainty bins, equal-mass bins and MCE (labelled variants) and the query-cleaning\n"
           "curve, exactly as in the STUN evaluation protocol, and the top-1 decision metrics\n"
           "(AUC-PR, recall at 100% precision, extended precision). Training-free uncertainties\n"
           "of each ranking (L2, PA, SUE) are evaluated beside the learned ones (--derived).\n"
           "Prints a table like the paper's Table I. Input: a run file (stun eval RUN.h5), the\n"
           "released STUN evaluation's result pickle with its split's structure file (stun eval\n"
           "RESULTS.pickle --data STRUCT.mat), or descriptors with their positions (stun eval\n"
           "--db-mu db.npy --q-mu q.npy, and --db-utm F --q-utm F or --data STRUCT.mat).");
  auto a = std::make_shared<EvalArgs>();
  a->cmd = &cmd;
  using Doc = OptionDoc;
  CliOptions o(cmd);
  o.positional("RUN", a->run,
               "a run file (.h5), or the released STUN evaluation's result pickle with --data; "
               "none for descriptor input",
               false);
  o.path(Doc("db-mu", "FILE", "database descriptors, .npy (Ndb x D, float32/float64)"), a->db_mu);
  o.path(Doc("q-mu", "FILE", "query descriptors, .npy (Nq x D)"), a->q_mu);
  o.path(Doc("db-sigma-sq", "FILE",
             "database variances, .npy (Ndb x Ds); optional, needs --q-sigma-sq"),
         a->db_sigma_sq);
  o.path(Doc("q-sigma-sq", "FILE", "query variances, .npy (Nq x Ds); enables calibration metrics"),
         a->q_sigma_sq);
  o.path(Doc("db-utm", "FILE", "database positions, .npy (Ndb x 2, easting/northing in metres)"),
         a->db_utm);
  o.path(Doc("q-utm", "FILE", "query positions, .npy (Nq x 2)"), a->q_utm);
  o.path(
      Doc("data", "STRUCT_FILE", "NetVLAD structure .mat giving positions, names and the radius"),
      a->data);
  o.text(Doc("name", "NAME",
             "method name for descriptor input (default: external) or a pickle (default: stun)"),
         a->name);
  o.real(Doc("radius", "M", "positive radius in metres").at_least(0), a->radius);
  cmd.get_option("--radius")
      ->default_str("the run's; sqrt(nonTrivPosDistSqThr) with --data; else 10");
  o.integer(Doc("k", "K", "descriptor input: the retrieval depth to store").at_least(1), a->k);
  cmd.get_option("--k")->default_str("max N value");
  o.text(Doc("n-values", "LIST", "N values for recall@N and mAP@N"), a->n_values);
  o.integer(Doc("bins", "B", "number of uncertainty bins, one fewer than the paper's M edges")
                .in_range(1, 1000),
            a->bins);
  o.text(Doc("binning", "KIND", "headline binning: zoomed (STUN) or equal-mass",
             {"zoomed", "equal-mass", "equal_mass", "quantile"}),
         a->binning);
  o.text(Doc("confidence", "KIND", "bin targets: rank (STUN) or value", {"rank", "value"}),
         a->confidence);
  o.text(Doc("reduction", "R",
             "variance to scalar: mean-sigma-sq, mean-sigma, mean-log-sigma-sq or harmonic-mean",
             {"mean-sigma-sq", "mean-sigma", "mean-log-sigma-sq", "harmonic-mean"}),
         a->reduction);
  o.text(Doc("methods", "LIST", "evaluate only these methods of a run file (comma separated)"),
         a->methods);
  o.path(Doc("out", "FILE",
             "write the run (descriptors, retrieval, positives; not the derived methods) to this "
             "HDF5 file"),
         a->out);
  o.path(Doc("json", "FILE", "write the metrics JSON to this file"), a->json);
  describe_derived_args(a->derived, o, "every method without a variance of its own");
  return [a] { return run_eval(*a); };
}

}  // namespace stun::cli
