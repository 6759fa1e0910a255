#include "core/jobs/experiment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/eval/table.h"
#include "core/io/run_file.h"
#include "core/jobs/stage_dir.h"
#include "core/model/presets.h"
#include "core/train/embed.h"
#include "core/train/pfe.h"
#include "core/train/student.h"
#include "core/train/teacher.h"
#include "core/util/atomic_file.h"
#include "core/util/clock.h"
#include "core/util/error.h"
#include "core/util/json_text.h"

namespace stun {
namespace fs = std::filesystem;

const std::vector<Table1Method>& table1_methods() {
  static const std::vector<Table1Method> m{
      {"triplet", "teacher", "Standard triplet"},
      {"mc_dropout", "mc_dropout", "MC Dropout"},
      {"pfe", "pfe", "PFE w/o MLS"},
      {"pfe_mls", "pfe_mls", "PFE w/ MLS"},
      {"btl", "btl", "BTL"},
      {"stun", "stun", "STUN"},
      {"stun_contrastive", "stun", "STUN (contrastive)"},
      {"stun_quadruplet", "stun", "STUN (quadruplet)"},
      // Not rows of the paper's table: the teachers of the last two rows,
      // so that claim 1 (student >= teacher) can be checked for every loss.
      {"teacher_contrastive", "teacher", "Contrastive teacher"},
      {"teacher_quadruplet", "teacher", "Quadruplet teacher"},
      // The student ablation (issue: the student's start, loss form and
      // epoch choice), trained and embedded only when asked for.
      {"stun_last", "stun", "STUN, last epoch", true},
      {"stun_trained_init", "stun", "STUN from the trained teacher", true},
      {"stun_trained_init_last", "stun", "STUN from the trained teacher, last epoch", true},
      {"stun_nll", "stun", "STUN, gaussian-nll", true},
      {"stun_nll_last", "stun", "STUN, gaussian-nll, last epoch", true},
  };
  return m;
}

std::vector<std::string> experiment_methods(const std::string& experiment) {
  if (experiment == "ablation") {
    return {"triplet",  "stun",         "stun_last", "stun_trained_init", "stun_trained_init_last",
            "stun_nll", "stun_nll_last"};
  }
  if (experiment != "table1")
    throw StunError("unknown experiment '" + experiment + "' (use table1 or ablation)");
  std::vector<std::string> names;
  for (const auto& m : table1_methods())
    if (!m.ablation) names.push_back(m.name);
  return names;
}

namespace {

using Clock = std::chrono::steady_clock;

std::string minutes(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%d:%02d", int(s) / 60, int(s) % 60);
  return buf;
}

// The methods to run: the options' own, or the experiment's. Throws for an
// unknown experiment or method and for settings no run can use.
std::vector<std::string> checked_methods(const Table1Options& opt) {
  experiment_methods(opt.experiment);  // throws for an unknown experiment
  if (opt.seeds.empty()) throw StunError("experiment table1: no seeds given");
  if (opt.mc_passes < 2) throw StunError("experiment table1: MC Dropout needs at least 2 passes");
  for (const auto& m : opt.methods) {
    bool known = false;
    for (const auto& t : table1_methods()) known = known || t.name == m;
    if (!known) {
      std::string names;
      for (const auto& t : table1_methods()) names += (names.empty() ? "" : ", ") + t.name;
      throw StunError("experiment table1: unknown method '" + m + "' (known: " + names + ")");
    }
  }
  return opt.methods.empty() ? experiment_methods(opt.experiment) : opt.methods;
}

// The best checkpoint of every model one seed trains; empty when not wanted.
struct SeedModels {
  fs::path triplet, stun, mc, pfe, btl, t_con, s_con, t_quad, s_quad, s_trained, s_nll;
};

// One seed of the experiment: its models trained (or reused) stage by stage
// in OUT/seedS/, the test split embedded by all of them, evaluated and
// written as that seed's tables.
class SeedRun {
 public:
  SeedRun(const Table1Options& opt, const JobContext& ctx, const std::vector<std::string>& methods,
          size_t seed_index, fs::path pretrained, Table1Result& result)
      : opt_(opt),
        ctx_(ctx),
        methods_(methods),
        pretrained_(std::move(pretrained)),
        first_(seed_index == 0),
        seed_(opt.seeds[seed_index]),
        dir_(opt.out_dir / ("seed" + std::to_string(seed_))),
        tag_("seed " + std::to_string(seed_) + ": "),
        result_(result) {
    fs::create_directories(dir_);
  }

  Table1SeedResult run() {
    const SeedModels models = train_models();
    RunFile run = embedded(models);
    return evaluated(run);
  }

 private:
  bool wanted(const std::string& name) const {
    return std::find(methods_.begin(), methods_.end(), name) != methods_.end();
  }
  bool wanted_any(std::initializer_list<const char*> names) const {
    return std::any_of(names.begin(), names.end(), [&](const char* n) { return wanted(n); });
  }
  bool table1() const { return opt_.experiment == "table1"; }
  void log(const std::string& s) const {
    if (opt_.log) opt_.log(s);
  }

  // Runs `train` in `dir` unless done.json is there; returns the best checkpoint.
  fs::path stage(const std::string& name, nlohmann::ordered_json settings,
                 const std::function<fs::path(bool resume)>& train) {
    settings["preset"] = to_json(opt_.preset);
    settings["seed"] = seed_;
    settings["max_steps_per_epoch"] = opt_.max_steps_per_epoch;
    const StageDir stage_dir(dir_ / name, settings);
    if (stage_dir.finished()) {
      log(tag_ + name + ": reused " + (stage_dir.dir() / "best.pt").string());
      return stage_dir.dir() / "best.pt";
    }
    const bool resume = stage_dir.resumable();
    const auto t0 = Clock::now();
    fs::path best = train(resume);
    const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
    stage_dir.mark_finished(best, secs);
    result_.stage_seconds["seed" + std::to_string(seed_) + "/" + name] = secs;
    log(tag_ + name + " trained in " + minutes(secs) + (resume ? " (resumed)" : ""));
    return best;
  }

  // The settings every trainer takes from the experiment.
  template <class Options>
  void fill_common(Options& o, const std::string& name, bool resume) const {
    o.train = opt_.train;
    o.val = opt_.val;
    o.preset = opt_.preset;
    o.out_dir = dir_ / name;
    o.seed = seed_;
    o.resume = resume;
    o.max_steps_per_epoch = opt_.max_steps_per_epoch;
    o.skip_bad_images = opt_.skip_bad_images;
  }

  // Starts from `init` when given (a baseline from the seed's teacher),
  // else from the experiment's pretrained net, else from random weights.
  fs::path teacher(const std::string& name, const std::string& loss, const std::string& method,
                   const fs::path& init = {}) {
    const fs::path pretrained = init.empty() ? pretrained_ : init;
    nlohmann::ordered_json settings{{"method", method}, {"loss", loss}};
    if (method == "mc_dropout") settings["dropout_p"] = opt_.dropout_p;
    if (method == "btl") settings["variance_init"] = kBtlVarianceInit;
    if (!pretrained.empty()) settings["pretrained"] = fs::absolute(pretrained).string();
    return stage(name, settings, [&](bool resume) {
      TeacherTrainOptions o;
      fill_common(o, name, resume);
      o.loss = loss;
      o.method = method;
      o.dropout_p = opt_.dropout_p;
      o.pretrained = pretrained;
      return train_teacher(o, ctx_).best_checkpoint;
    });
  }

  fs::path student(const std::string& name, const fs::path& teacher_ckpt,
                   const std::string& init = StudentTrainOptions().init,
                   const std::string& loss_form = StudentTrainOptions().loss_form) {
    // The student's start, loss and selection rule are recorded, so a
    // folder trained by other settings is not taken for this one.
    const StudentTrainOptions defaults;
    const nlohmann::ordered_json settings{{"method", "stun"},
                                          {"teacher", fs::absolute(teacher_ckpt).string()},
                                          {"init", init},
                                          {"student_loss", loss_form},
                                          {"select_by", defaults.select_by},
                                          {"recall_tolerance", defaults.recall_tolerance}};
    return stage(name, settings, [&](bool resume) {
      StudentTrainOptions o;
      fill_common(o, name, resume);
      o.init = init;
      o.loss_form = loss_form;
      o.teacher = teacher_ckpt;
      return train_student(o, ctx_).best_checkpoint;
    });
  }

  fs::path pfe(const fs::path& teacher_ckpt) {
    const nlohmann::ordered_json settings{{"method", "pfe"},
                                          {"teacher", fs::absolute(teacher_ckpt).string()}};
    return stage("pfe", settings, [&](bool resume) {
      PfeTrainOptions o;
      fill_common(o, "pfe", resume);
      o.teacher = teacher_ckpt;
      return train_pfe(o, ctx_).best_checkpoint;
    });
  }

  // Trains, or reuses, every model the wanted methods need, teachers first.
  SeedModels train_models() {
    SeedModels m;
    const bool from_teacher =
        opt_.baselines_from_teacher && (wanted("mc_dropout") || wanted("btl"));
    if (wanted_any({"triplet", "pfe", "pfe_mls", "stun", "stun_last", "stun_trained_init",
                    "stun_trained_init_last", "stun_nll", "stun_nll_last"}) ||
        from_teacher) {
      if (first_ && !opt_.reuse_teacher.empty()) {
        m.triplet = opt_.reuse_teacher;
        log(tag_ + "triplet teacher reused from " + m.triplet.string());
      } else {
        m.triplet = teacher("teacher", "triplet", "teacher");
      }
    }
    if (wanted_any({"stun", "stun_last"})) {
      if (first_ && !opt_.reuse_student.empty()) {
        m.stun = opt_.reuse_student;
        log(tag_ + "STUN student reused from " + m.stun.string());
      } else {
        m.stun = student("student", m.triplet);
      }
    }
    const fs::path init = opt_.baselines_from_teacher ? m.triplet : fs::path();
    if (wanted("mc_dropout")) m.mc = teacher("mc_dropout", "triplet", "mc_dropout", init);
    if (wanted("pfe") || wanted("pfe_mls")) m.pfe = pfe(m.triplet);
    if (wanted("btl")) m.btl = teacher("btl", "triplet", "btl", init);
    if (wanted("stun_contrastive") || wanted("teacher_contrastive"))
      m.t_con = teacher("teacher_contrastive", "contrastive", "teacher");
    if (wanted("stun_contrastive")) m.s_con = student("student_contrastive", m.t_con);
    if (wanted("stun_quadruplet") || wanted("teacher_quadruplet"))
      m.t_quad = teacher("teacher_quadruplet", "quadruplet", "teacher");
    if (wanted("stun_quadruplet")) m.s_quad = student("student_quadruplet", m.t_quad);
    if (wanted_any({"stun_trained_init", "stun_trained_init_last"}))
      m.s_trained = student("student_trained_init", m.triplet, "trained-teacher");
    if (wanted_any({"stun_nll", "stun_nll_last"}))
      m.s_nll = student("student_nll", m.triplet, StudentTrainOptions().init, "gaussian-nll");
    return m;
  }

  // The wanted methods' models, in the run file's order.
  std::vector<ModelSpec> specs_of(const SeedModels& m) const {
    // The last epoch of a student: last.pt beside its best.pt.
    auto last_of = [](const fs::path& best) { return best.parent_path() / "last.pt"; };
    std::vector<ModelSpec> specs;
    for (const ModelSpec& spec :
         std::vector<ModelSpec>{{"triplet", m.triplet, false},
                                {"mc_dropout", m.mc, false},
                                {"pfe", m.pfe, false},
                                {"pfe_mls", m.pfe, true},
                                {"btl", m.btl, false},
                                {"stun", m.stun, false},
                                {"stun_contrastive", m.s_con, false},
                                {"stun_quadruplet", m.s_quad, false},
                                {"teacher_contrastive", m.t_con, false},
                                {"teacher_quadruplet", m.t_quad, false},
                                {"stun_last", last_of(m.stun), false},
                                {"stun_trained_init", m.s_trained, false},
                                {"stun_trained_init_last", last_of(m.s_trained), false},
                                {"stun_nll", m.s_nll, false},
                                {"stun_nll_last", last_of(m.s_nll), false}}) {
      if (wanted(spec.name)) specs.push_back(spec);
    }
    return specs;
  }

  fs::path run_path() const { return dir_ / (std::string(table1() ? "run" : "ablation") + ".h5"); }

  // One run file with every method (run.h5 for Table I, ablation.h5),
  // reused only when made from the same methods.
  RunFile embedded(const SeedModels& models) {
    const std::vector<ModelSpec> specs = specs_of(models);
    const fs::path path = run_path();
    const fs::path done = dir_ / (std::string(table1() ? "run" : "ablation") + ".done.json");
    nlohmann::ordered_json names = nlohmann::ordered_json::array();
    for (const auto& m : specs) names.push_back(m.name);
    bool reuse = false;
    if (fs::exists(done) && fs::exists(path)) {
      try {
        reuse = nlohmann::ordered_json::parse(read_text_file(done))
                    .value("methods", nlohmann::ordered_json()) == names;
      } catch (const nlohmann::json::exception&) {
        reuse = false;
      }
    }
    if (reuse) {
      RunFile run = read_run_file(path);
      log(tag_ + "run file reused: " + path.string());
      return run;
    }
    const auto t0 = Clock::now();
    EmbedRunOptions eo;
    eo.mc_passes = opt_.mc_passes;
    RunFile run = embed_run(opt_.test, specs, eo, ctx_);
    write_run_file(path, run);
    const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
    write_text_atomically(
        done, json_text(nlohmann::ordered_json{{"seconds", secs}, {"methods", names}}, 2) + "\n");
    result_.stage_seconds["seed" + std::to_string(seed_) + "/embed"] = secs;
    log(tag_ + "test split embedded by " + std::to_string(specs.size()) + " methods in " +
        minutes(secs) + " -> " + path.string());
    return run;
  }

  // Evaluates the run (with Table I's derived rows) and writes the seed's
  // tables and, when a nuisance CSV is given, its nuisance correlations.
  Table1SeedResult evaluated(RunFile& run) {
    if (table1()) {
      // Derived rows only of bases this run holds (a --methods subset may
      // leave the triplet teacher out).
      DerivedOptions d = opt_.derived;
      d.bases.erase(std::remove_if(d.bases.begin(), d.bases.end(),
                                   [&](const std::string& b) { return !run.find_method(b); }),
                    d.bases.end());
      add_derived_methods(run, d);
    }
    Table1SeedResult sr;
    sr.seed = seed_;
    sr.run_file = run_path();
    sr.evaluated = evaluate_run(run, {}, ctx_);
    if (table1()) {
      std::vector<TableRow> rows;
      for (const auto& [name, e] : sr.evaluated.methods) rows.push_back({table1_label(name), &e});
      write_text_atomically(dir_ / "table1.csv", format_table_csv(rows));
      write_text_atomically(dir_ / "table1.md", format_table_markdown(rows));
      write_text_atomically(dir_ / "table1.tex", format_table_latex(rows));
    } else {
      const std::vector<Table1SeedResult> one{sr};
      write_text_atomically(dir_ / "ablation.csv", format_seed_table_csv(one, opt_.experiment));
      write_text_atomically(dir_ / "ablation.md", format_seed_table_markdown(one, opt_.experiment));
    }
    if (table1() && !opt_.nuisance_csv.empty() && fs::exists(opt_.nuisance_csv)) {
      const auto nuis = read_query_nuisances(opt_.nuisance_csv, run.dataset.q_images);
      sr.nuisance = nuisance_correlations(run, nuis);
      write_text_atomically(dir_ / "nuisance.csv", format_nuisance_csv(sr.nuisance));
      write_text_atomically(dir_ / "nuisance.md", format_nuisance_markdown(sr.nuisance));
    }
    return sr;
  }

  const Table1Options& opt_;
  const JobContext& ctx_;
  const std::vector<std::string>& methods_;
  const fs::path pretrained_;  // the experiment's pretrained net, or empty
  const bool first_;
  const uint64_t seed_;
  const fs::path dir_;
  const std::string tag_;
  Table1Result& result_;
};

// Each nuisance correlation's mean over the seeds that have it finite.
std::vector<NuisanceRow> mean_nuisance(const std::vector<Table1SeedResult>& seeds) {
  std::vector<NuisanceRow> mean = seeds.front().nuisance;
  for (auto& row : mean) {
    for (size_t c = 0; c < row.rho.size(); ++c) {
      double sum = 0;
      int n = 0;
      for (const auto& s : seeds) {
        for (const auto& r : s.nuisance) {
          if (r.method == row.method && std::isfinite(r.rho[c])) sum += r.rho[c], ++n;
        }
      }
      row.rho[c] = n > 0 ? sum / n : std::nan("");
    }
  }
  return mean;
}

// The experiment's pretraining stage (Table1Options::pretrain_data): a
// triplet teacher on the corpus, reused when finished with the same
// settings; its best checkpoint, or empty without a corpus.
fs::path pretrained_net(const Table1Options& opt, const JobContext& ctx, Table1Result& result) {
  if (opt.pretrain_data.empty()) return {};
  const StageDir stage(opt.out_dir / "pretrain",
                       {{"method", "teacher"},
                        {"loss", "triplet"},
                        {"data", fs::absolute(opt.pretrain_data).string()},
                        {"preset", to_json(opt.preset)},
                        {"seed", opt.pretrain_seed},
                        {"max_steps_per_epoch", opt.max_steps_per_epoch}});
  if (stage.finished()) {
    if (opt.log) opt.log("pretrain: reused " + (stage.dir() / "best.pt").string());
    return stage.dir() / "best.pt";
  }
  TeacherTrainOptions o;
  o.train = opt.pretrain_train;
  o.val = opt.pretrain_val;
  o.preset = opt.preset;
  o.loss = "triplet";
  o.out_dir = stage.dir();
  o.seed = opt.pretrain_seed;
  o.resume = stage.resumable();
  o.max_steps_per_epoch = opt.max_steps_per_epoch;
  o.skip_bad_images = opt.skip_bad_images;
  const auto t0 = Clock::now();
  const fs::path best = train_teacher(o, ctx).best_checkpoint;
  const double secs = seconds_since(t0);
  stage.mark_finished(best, secs);
  result.stage_seconds["pretrain"] = secs;
  if (opt.log)
    opt.log("pretrain trained in " + minutes(secs) + " on " + opt.pretrain_data.string());
  return best;
}

}  // namespace

Table1Result run_table1(const Table1Options& opt, const JobContext& ctx) {
  const std::vector<std::string> methods = checked_methods(opt);
  fs::create_directories(opt.out_dir);
  Table1Result result;
  const fs::path pretrained = pretrained_net(opt, ctx, result);
  for (size_t si = 0; si < opt.seeds.size(); ++si) {
    Table1SeedResult sr = SeedRun(opt, ctx, methods, si, pretrained, result).run();
    result.seeds.push_back(std::move(sr));
  }
  const std::string& x = opt.experiment;
  write_text_atomically(opt.out_dir / (x + ".csv"), format_seed_table_csv(result.seeds, x));
  result.table_markdown = format_seed_table_markdown(result.seeds, x);
  write_text_atomically(opt.out_dir / (x + ".md"), result.table_markdown);
  write_text_atomically(opt.out_dir / (x + ".tex"), format_seed_table_latex(result.seeds, x));
  if (!result.seeds.front().nuisance.empty()) {
    const std::vector<NuisanceRow> mean = mean_nuisance(result.seeds);
    write_text_atomically(opt.out_dir / "nuisance.csv", format_nuisance_csv(mean));
    result.nuisance_markdown = format_nuisance_markdown(mean);
    write_text_atomically(opt.out_dir / "nuisance.md", result.nuisance_markdown);
  }
  return result;
}

}  // namespace stun
