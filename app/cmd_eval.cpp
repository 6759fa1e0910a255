// stun eval: metrics from a run file or from .npy descriptors.

#include <cstdio>
#include <iostream>

#include "app/args.h"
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

namespace stun::cli {
namespace {

EvalOptions eval_options(const Args& a) {
  EvalOptions o;
  if (auto v = a.get("n-values")) o.n_values = parse_int_list(*v, "n-values");
  const int64_t bins = a.get_int("bins", 10);
  if (bins < 1 || bins > 1000)
    throw StunError("--bins must be between 1 and 1000, got " + std::to_string(bins));
  o.num_edges = int(bins) + 1;
  if (auto v = a.get("binning")) o.binning = parse_binning(*v);
  if (auto v = a.get("reduction")) o.reduction = parse_reduction(*v);
  if (auto v = a.get("confidence")) {
    if (*v == "rank")
      o.confidence = ConfidenceKind::Rank;
    else if (*v == "value")
      o.confidence = ConfidenceKind::Value;
    else
      throw StunError("--confidence must be 'rank' or 'value', got '" + *v + "'");
  }
  return o;
}

// The dataset for descriptor input: a structure file, or two UTM arrays.
PlaceDataset dataset_from_args(const Args& a) {
  if (auto data = a.get("data")) {
    if (a.has("db-utm") || a.has("q-utm")) {
      throw StunError("give either --data or --db-utm/--q-utm, not both");
    }
    return read_structure_file(*data);
  }
  auto db = a.get("db-utm"), q = a.get("q-utm");
  if (!db || !q) {
    throw StunError("positions are needed: --data STRUCT_FILE, or both --db-utm and --q-utm");
  }
  PlaceDataset d;
  d.name = "descriptors";
  d.utm_db = read_npy_f64(*db);
  d.utm_q = read_npy_f64(*q);
  for (auto [m, f] : {std::pair{&d.utm_db, *db}, std::pair{&d.utm_q, *q}}) {
    if (m->cols != 2) {
      throw StunError(f + ": UTM positions have shape " + m->shape() +
                      ", expected N x 2 (easting, northing)");
    }
  }
  d.db_images.assign(size_t(d.utm_db.rows), "");
  d.q_images.assign(size_t(d.utm_q.rows), "");
  return d;
}

// Reads an optional variance array; a file's problems are reported by name.
MatrixF read_sigma(const Args& a, const std::string& opt, int64_t rows,
                   const std::string& mu_file) {
  auto f = a.get(opt);
  if (!f) return MatrixF();
  MatrixF s = read_npy_f32(*f);
  if (s.rows != rows) {
    throw StunError(*f + ": has " + std::to_string(s.rows) + " rows but " + mu_file + " has " +
                    std::to_string(rows));
  }
  require_finite(s, *f);
  return s;
}

RunFile run_from_descriptors(const Args& a, const EvalOptions& eo, TerminalProgress& bar) {
  auto db_file = a.get("db-mu"), q_file = a.get("q-mu");
  if (!db_file || !q_file) throw StunError("give a run file, or both --db-mu and --q-mu");
  // Checked before any work: at Pittsburgh250k size the evaluation is a minute.
  // Query-only variances are what most evaluations have, and all the
  // per-query uncertainty needs; database variances alone give nothing.
  if (a.has("db-sigma-sq") && !a.has("q-sigma-sq"))
    throw StunError(
        "stun eval: --db-sigma-sq needs --q-sigma-sq (the per-query uncertainty and every "
        "calibration metric come from the query variances); give --q-sigma-sq too");
  PlaceDataset dataset = dataset_from_args(a);
  MethodDescriptors m;
  m.name = a.get_or("name", "external");
  m.db_mu = read_npy_f32(*db_file);
  m.q_mu = read_npy_f32(*q_file);
  if (m.db_mu.cols != m.q_mu.cols) {
    throw StunError(*db_file + " has D = " + std::to_string(m.db_mu.cols) + " but " + *q_file +
                    " has D = " + std::to_string(m.q_mu.cols));
  }
  const std::string pos_db = a.get_or("data", a.get_or("db-utm", "")),
                    pos_q = a.get_or("data", a.get_or("q-utm", ""));
  if (m.db_mu.rows != dataset.num_db()) {
    throw StunError(*db_file + " has " + std::to_string(m.db_mu.rows) + " rows but " + pos_db +
                    " has " + std::to_string(dataset.num_db()) + " database positions");
  }
  if (m.q_mu.rows != dataset.num_queries()) {
    throw StunError(*q_file + " has " + std::to_string(m.q_mu.rows) + " rows but " + pos_q +
                    " has " + std::to_string(dataset.num_queries()) + " query positions");
  }
  require_finite(m.db_mu, *db_file);
  require_finite(m.q_mu, *q_file);
  m.db_sigma_sq = read_sigma(a, "db-sigma-sq", m.db_mu.rows, *db_file);
  m.q_sigma_sq = read_sigma(a, "q-sigma-sq", m.q_mu.rows, *q_file);
  const double radius = a.get_double("radius", a.has("data") ? dataset.stun_radius() : 10.0);
  const int max_n = *std::max_element(eo.n_values.begin(), eo.n_values.end());
  const int64_t k = std::max<int64_t>(max_n, a.get_int("k", max_n));
  std::vector<MethodDescriptors> methods;
  methods.push_back(std::move(m));
  return build_run(dataset, std::move(methods), radius, k, bar.context());
}

}  // namespace

int cmd_eval(const Argv& argv) {
  Args a(
      "eval",
      "stun eval RUN.h5 [options]\n"
      "       stun eval RESULTS.pickle --data STRUCT.mat [options]  (the released STUN "
      "evaluation's)\n"
      "       stun eval --db-mu db.npy --q-mu q.npy (--db-utm F --q-utm F | --data STRUCT.mat) "
      "[options]",
      "Computes recall@N, mAP@N, AP, and for methods with variances ECE over STUN's zoomed\n"
      "uncertainty bins, equal-mass bins and MCE (labelled variants) and the query-cleaning\n"
      "curve, exactly as in the STUN evaluation protocol, and the top-1 decision metrics\n"
      "(AUC-PR, recall at 100% precision, extended precision). Training-free uncertainties\n"
      "of each ranking (L2, PA, SUE) are evaluated beside the learned ones (--derived).\n"
      "Prints a table like the paper's Table I.",
      {{"db-mu", "FILE", "database descriptors, .npy (Ndb x D, float32/float64)"},
       {"q-mu", "FILE", "query descriptors, .npy (Nq x D)"},
       {"db-sigma-sq", "FILE", "database variances, .npy (Ndb x Ds); optional, needs --q-sigma-sq"},
       {"q-sigma-sq", "FILE", "query variances, .npy (Nq x Ds); enables calibration metrics"},
       {"db-utm", "FILE", "database positions, .npy (Ndb x 2, easting/northing in metres)"},
       {"q-utm", "FILE", "query positions, .npy (Nq x 2)"},
       {"data", "STRUCT_FILE", "NetVLAD structure .mat giving positions, names and the radius"},
       {"name", "NAME", "method name for descriptor input (default: external)"},
       {"radius", "M",
        "positive radius in metres (default: the run's; sqrt(nonTrivPosDistSqThr) "
        "with --data; else 10)"},
       {"k", "K", "retrieval depth to store (default: max N value)"},
       {"n-values", "LIST", "N values for recall@N and mAP@N (default: 1,5,10)"},
       {"bins", "B", "number of uncertainty bins (default: 10, i.e. the paper's M = 11 edges)"},
       {"binning", "KIND", "headline binning: zoomed (STUN, default) or equal-mass"},
       {"confidence", "KIND", "bin targets: rank (STUN, default) or value"},
       {"reduction", "R",
        "variance to scalar: mean-sigma-sq (default), mean-sigma, "
        "mean-log-sigma-sq, harmonic-mean"},
       {"methods", "LIST", "evaluate only these methods of a run file (comma separated)"},
       {"out", "FILE",
        "write the run (descriptors, retrieval, positives; not the derived methods) to this "
        "HDF5 file"},
       {"json", "FILE", "write the metrics JSON to this file"}});
  for (OptionSpec& o : derived_option_specs("every method without a variance of its own"))
    a.add_option(std::move(o));
  if (!a.parse(argv)) return 0;
  const EvalOptions eo = eval_options(a);
  TerminalProgress bar;
  RunFile run;
  if (a.positionals().size() > 1) throw StunError("stun eval: give at most one run file");
  const bool from_run = !a.positionals().empty();
  const bool from_pickle = from_run && looks_like_pickle(a.positionals().front());
  if (from_pickle) {
    // The released STUN evaluation's result pickle, with its structure file.
    const auto data = a.get("data");
    if (!data)
      throw StunError("stun eval: " + a.positionals().front() +
                      " is a pickle; give its split's structure file with --data STRUCT.mat");
    StunPickleImport im;
    im.name = a.get_or("name", "stun");
    run = import_stun_pickle(a.positionals().front(), *data, "", "", im, bar.context());
    bar.finish();
    for (const auto& n : im.notes) std::cout << "note: " << n << "\n";
  } else if (from_run) {
    for (const char* opt :
         {"db-mu", "q-mu", "db-sigma-sq", "q-sigma-sq", "db-utm", "q-utm", "data", "name"}) {
      if (a.has(opt))
        throw StunError(std::string("stun eval: --") + opt +
                        " is for descriptor input, not with a run file");
    }
    // The metrics need the retrieval, the positions and the query variances,
    // not the descriptors (several GB at Pittsburgh250k size); --out
    // rewrites the whole run, so then everything is read.
    run =
        read_run_file(a.positionals().front(), a.has("out") ? RunReadOptions() : viewing_options());
  } else {
    run = run_from_descriptors(a, eo, bar);
  }
  add_derived(run, derived_options(a), std::cout);
  EvaluateRunOptions ro;
  ro.eval = eo;
  if (a.has("radius") && from_run) ro.radius_m = a.get_double("radius", 10.0);
  if (auto m = a.get("methods")) ro.methods = split_list(*m);
  const nlohmann::ordered_json metrics =
      evaluate_and_print(std::cout, run, ro, bar.context(), [&] { bar.finish(); });
  if (auto out = a.get("out")) {
    write_run_file(*out, run);
    std::cout << "run file: " << *out << "\n";
  }
  if (auto js = a.get("json")) {
    write_metrics_json(*js, metrics);
    std::cout << "metrics JSON: " << *js << "\n";
  }
  return 0;
}

}  // namespace stun::cli
