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
#include "core/util/error.h"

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

}  // namespace

Table1Result run_table1(const Table1Options& opt, const JobContext& ctx) {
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
  const std::vector<std::string> methods =
      opt.methods.empty() ? experiment_methods(opt.experiment) : opt.methods;
  auto wanted = [&](const std::string& name) {
    return std::find(methods.begin(), methods.end(), name) != methods.end();
  };
  auto wanted_any = [&](std::initializer_list<const char*> names) {
    return std::any_of(names.begin(), names.end(), [&](const char* n) { return wanted(n); });
  };
  const bool table1 = opt.experiment == "table1";
  fs::create_directories(opt.out_dir);
  Table1Result result;
  auto log = [&](const std::string& s) {
    if (opt.log) opt.log(s);
  };
  for (size_t si = 0; si < opt.seeds.size(); ++si) {
    const uint64_t seed = opt.seeds[si];
    const fs::path sd = opt.out_dir / ("seed" + std::to_string(seed));
    fs::create_directories(sd);
    const std::string tag = "seed " + std::to_string(seed) + ": ";
    // Runs `train` in `dir` unless done.json is there; returns the best checkpoint.
    auto stage = [&](const std::string& name, nlohmann::ordered_json settings,
                     const std::function<fs::path(bool resume)>& train) {
      settings["preset"] = to_json(opt.preset);
      settings["seed"] = seed;
      settings["max_steps_per_epoch"] = opt.max_steps_per_epoch;
      const StageDir stage_dir(sd / name, settings);
      if (stage_dir.finished()) {
        log(tag + name + ": reused " + (stage_dir.dir() / "best.pt").string());
        return stage_dir.dir() / "best.pt";
      }
      const bool resume = stage_dir.resumable();
      const auto t0 = Clock::now();
      const fs::path best = train(resume);
      const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
      stage_dir.mark_finished(best, secs);
      result.stage_seconds["seed" + std::to_string(seed) + "/" + name] = secs;
      log(tag + name + " trained in " + minutes(secs) + (resume ? " (resumed)" : ""));
      return best;
    };
    auto teacher = [&](const std::string& name, const std::string& loss, const std::string& method,
                       const fs::path& pretrained = {}) {
      nlohmann::ordered_json settings{{"method", method}, {"loss", loss}};
      if (method == "mc_dropout") settings["dropout_p"] = opt.dropout_p;
      if (!pretrained.empty()) settings["pretrained"] = fs::absolute(pretrained).string();
      return stage(name, settings, [&](bool resume) {
        TeacherTrainOptions o;
        o.train = opt.train;
        o.val = opt.val;
        o.preset = opt.preset;
        o.loss = loss;
        o.method = method;
        o.dropout_p = opt.dropout_p;
        o.pretrained = pretrained;
        o.out_dir = sd / name;
        o.seed = seed;
        o.resume = resume;
        o.max_steps_per_epoch = opt.max_steps_per_epoch;
        o.skip_bad_images = opt.skip_bad_images;
        return train_teacher(o, ctx).best_checkpoint;
      });
    };
    auto student = [&](const std::string& name, const fs::path& teacher_ckpt,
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
        o.init = init;
        o.loss_form = loss_form;
        o.train = opt.train;
        o.val = opt.val;
        o.teacher = teacher_ckpt;
        o.preset = opt.preset;
        o.out_dir = sd / name;
        o.seed = seed;
        o.resume = resume;
        o.max_steps_per_epoch = opt.max_steps_per_epoch;
        o.skip_bad_images = opt.skip_bad_images;
        return train_student(o, ctx).best_checkpoint;
      });
    };
    const bool first = si == 0;
    fs::path triplet, stun, mc, pfe, btl, t_con, s_con, t_quad, s_quad;
    const bool from_teacher = opt.baselines_from_teacher && (wanted("mc_dropout") || wanted("btl"));
    if (wanted_any({"triplet", "pfe", "pfe_mls", "stun", "stun_last", "stun_trained_init",
                    "stun_trained_init_last", "stun_nll", "stun_nll_last"}) ||
        from_teacher) {
      if (first && !opt.reuse_teacher.empty()) {
        triplet = opt.reuse_teacher;
        log(tag + "triplet teacher reused from " + triplet.string());
      } else {
        triplet = teacher("teacher", "triplet", "teacher");
      }
    }
    if (wanted_any({"stun", "stun_last"})) {
      if (first && !opt.reuse_student.empty()) {
        stun = opt.reuse_student;
        log(tag + "STUN student reused from " + stun.string());
      } else {
        stun = student("student", triplet);
      }
    }
    const fs::path init = opt.baselines_from_teacher ? triplet : fs::path();
    if (wanted("mc_dropout")) mc = teacher("mc_dropout", "triplet", "mc_dropout", init);
    if (wanted("pfe") || wanted("pfe_mls")) {
      const nlohmann::ordered_json settings{{"method", "pfe"},
                                            {"teacher", fs::absolute(triplet).string()}};
      pfe = stage("pfe", settings, [&](bool resume) {
        PfeTrainOptions o;
        o.train = opt.train;
        o.val = opt.val;
        o.teacher = triplet;
        o.preset = opt.preset;
        o.out_dir = sd / "pfe";
        o.seed = seed;
        o.resume = resume;
        o.max_steps_per_epoch = opt.max_steps_per_epoch;
        o.skip_bad_images = opt.skip_bad_images;
        return train_pfe(o, ctx).best_checkpoint;
      });
    }
    if (wanted("btl")) btl = teacher("btl", "triplet", "btl", init);
    if (wanted("stun_contrastive") || wanted("teacher_contrastive"))
      t_con = teacher("teacher_contrastive", "contrastive", "teacher");
    if (wanted("stun_contrastive")) s_con = student("student_contrastive", t_con);
    if (wanted("stun_quadruplet") || wanted("teacher_quadruplet"))
      t_quad = teacher("teacher_quadruplet", "quadruplet", "teacher");
    if (wanted("stun_quadruplet")) s_quad = student("student_quadruplet", t_quad);
    fs::path s_trained, s_nll;
    if (wanted_any({"stun_trained_init", "stun_trained_init_last"}))
      s_trained = student("student_trained_init", triplet, "trained-teacher");
    if (wanted_any({"stun_nll", "stun_nll_last"}))
      s_nll = student("student_nll", triplet, StudentTrainOptions().init, "gaussian-nll");
    // The last epoch of a student: last.pt beside its best.pt.
    auto last_of = [](const fs::path& best) { return best.parent_path() / "last.pt"; };

    // One run file with every method (run.h5 for Table I, ablation.h5).
    const std::string base = table1 ? "run" : "ablation";
    const fs::path run_path = sd / (base + ".h5"), run_done = sd / (base + ".done.json");
    RunFile run;
    std::vector<ModelSpec> specs;
    for (const ModelSpec& m :
         std::vector<ModelSpec>{{"triplet", triplet, false},
                                {"mc_dropout", mc, false},
                                {"pfe", pfe, false},
                                {"pfe_mls", pfe, true},
                                {"btl", btl, false},
                                {"stun", stun, false},
                                {"stun_contrastive", s_con, false},
                                {"stun_quadruplet", s_quad, false},
                                {"teacher_contrastive", t_con, false},
                                {"teacher_quadruplet", t_quad, false},
                                {"stun_last", last_of(stun), false},
                                {"stun_trained_init", s_trained, false},
                                {"stun_trained_init_last", last_of(s_trained), false},
                                {"stun_nll", s_nll, false},
                                {"stun_nll_last", last_of(s_nll), false}}) {
      if (wanted(m.name)) specs.push_back(m);
    }
    nlohmann::ordered_json names = nlohmann::ordered_json::array();
    for (const auto& m : specs) names.push_back(m.name);
    // Reused only when made from the same methods.
    bool reuse = false;
    if (fs::exists(run_done) && fs::exists(run_path)) {
      try {
        reuse = nlohmann::ordered_json::parse(read_text_file(run_done))
                    .value("methods", nlohmann::ordered_json()) == names;
      } catch (const nlohmann::json::exception&) {
        reuse = false;
      }
    }
    if (reuse) {
      run = read_run_file(run_path);
      log(tag + "run file reused: " + run_path.string());
    } else {
      const auto t0 = Clock::now();
      EmbedRunOptions eo;
      eo.mc_passes = opt.mc_passes;
      run = embed_run(opt.test, specs, eo, ctx);
      write_run_file(run_path, run);
      const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
      write_text_atomically(
          run_done, nlohmann::ordered_json{{"seconds", secs}, {"methods", names}}.dump(2) + "\n");
      result.stage_seconds["seed" + std::to_string(seed) + "/embed"] = secs;
      log(tag + "test split embedded by " + std::to_string(specs.size()) + " methods in " +
          minutes(secs) + " -> " + run_path.string());
    }
    if (table1) {
      // Derived rows only of bases this run holds (a --methods subset may
      // leave the triplet teacher out).
      DerivedOptions d = opt.derived;
      d.bases.erase(std::remove_if(d.bases.begin(), d.bases.end(),
                                   [&](const std::string& b) { return !run.find_method(b); }),
                    d.bases.end());
      add_derived_methods(run, d);
    }
    Table1SeedResult sr;
    sr.seed = seed;
    sr.run_file = run_path;
    sr.evaluated = evaluate_run(run, {}, ctx);
    if (table1) {
      std::vector<TableRow> rows;
      for (const auto& [name, e] : sr.evaluated.methods) rows.push_back({table1_label(name), &e});
      write_text_atomically(sd / "table1.csv", format_table_csv(rows));
      write_text_atomically(sd / "table1.md", format_table_markdown(rows));
      write_text_atomically(sd / "table1.tex", format_table_latex(rows));
    } else {
      const std::vector<Table1SeedResult> one{sr};
      write_text_atomically(sd / "ablation.csv", format_seed_table_csv(one, opt.experiment));
      write_text_atomically(sd / "ablation.md", format_seed_table_markdown(one, opt.experiment));
    }
    if (table1 && !opt.nuisance_csv.empty() && fs::exists(opt.nuisance_csv)) {
      const auto nuis = read_query_nuisances(opt.nuisance_csv, run.dataset.q_images);
      sr.nuisance = nuisance_correlations(run, nuis);
      write_text_atomically(sd / "nuisance.csv", format_nuisance_csv(sr.nuisance));
      write_text_atomically(sd / "nuisance.md", format_nuisance_markdown(sr.nuisance));
    }
    result.seeds.push_back(std::move(sr));
  }
  const std::string& x = opt.experiment;
  write_text_atomically(opt.out_dir / (x + ".csv"), format_seed_table_csv(result.seeds, x));
  result.table_markdown = format_seed_table_markdown(result.seeds, x);
  write_text_atomically(opt.out_dir / (x + ".md"), result.table_markdown);
  write_text_atomically(opt.out_dir / (x + ".tex"), format_seed_table_latex(result.seeds, x));
  // Nuisance correlations: mean over seeds.
  if (!result.seeds.front().nuisance.empty()) {
    std::vector<NuisanceRow> mean = result.seeds.front().nuisance;
    for (auto& row : mean) {
      for (size_t c = 0; c < row.rho.size(); ++c) {
        double sum = 0;
        int n = 0;
        for (const auto& s : result.seeds) {
          for (const auto& r : s.nuisance) {
            if (r.method == row.method && std::isfinite(r.rho[c])) sum += r.rho[c], ++n;
          }
        }
        row.rho[c] = n > 0 ? sum / n : std::nan("");
      }
    }
    write_text_atomically(opt.out_dir / "nuisance.csv", format_nuisance_csv(mean));
    result.nuisance_markdown = format_nuisance_markdown(mean);
    write_text_atomically(opt.out_dir / "nuisance.md", result.nuisance_markdown);
  }
  return result;
}

}  // namespace stun
