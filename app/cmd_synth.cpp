// stun synth: generate the synthetic city benchmark in the NetVLAD layout.

#include <algorithm>
#include <cstdio>
#include <memory>

#include "app/commands.h"
#include "app/terminal.h"
#include "core/synth/synth_job.h"

namespace stun::cli {

namespace {

// The command line of `stun synth`: SynthOptions, and its seed as the
// signed integer an option binds to.
struct SynthArgs {
  synth::SynthOptions options;
  int64_t seed = int64_t(options.seed);
};

// Generates the city and prints its splits, warning about a sparse database.
int run_synth_command(const synth::SynthOptions& o) {
  TerminalProgress bar;
  const synth::SynthSummary s = synth::run_synth(o, bar.context());
  bar.finish();
  std::printf("synthetic city '%s' (preset %s, seed %llu, %dx%d px) in %s, %.1f s\n",
              synth::kDatasetName, s.preset.name.c_str(), (unsigned long long)s.seed,
              s.preset.width, s.preset.height, o.out.string().c_str(), s.seconds);
  std::printf("%-6s %9s %8s %13s %16s %18s\n", "split", "database", "queries", "limited view",
              "positive <=10 m", "pixel r@1 (16x16)");
  for (const auto& sp : s.splits) {
    std::printf("%-6s %9lld %8lld %6lld (%3.0f%%) %15.1f%% %18.3f\n", sp.name.c_str(),
                (long long)sp.num_db, (long long)sp.num_queries, (long long)sp.limited_view,
                100.0 * double(sp.limited_view) / double(std::max<int64_t>(1, sp.num_queries)),
                100.0 * sp.with_positive_10m, sp.pixel_recall1);
  }
  std::printf("structure files: %s/structure/%s_{train,val,test}.mat\n", o.out.string().c_str(),
              synth::kDatasetName);
  for (const auto& sp : s.splits) {
    if (sp.with_positive_10m < 0.9) {
      std::fprintf(
          stderr,
          "stun synth: warning: only %.1f%% of the %s queries have a database image within "
          "10 m; the database is too sparse for this city (raise --db)\n",
          100.0 * sp.with_positive_10m, sp.name.c_str());
    }
  }
  return 0;
}

}  // namespace

Run define_synth(CLI::App& cmd) {
  describe(
      cmd,
      "Generates the synthetic city: a procedural city of streets and buildings with their own\n"
      "facades, photographed along its streets (database: clear conditions, several headings per\n"
      "place) and at other positions under other conditions (queries: time of day, haze,\n"
      "season, occluding vehicles and pedestrians, blur, noise, exposure, JPEG; a share facing a\n"
      "close wall or a vehicle). Train, val and test cover disjoint parts of the city. Writes\n"
      "DIR/database/, DIR/queries/, DIR/structure/synthcity_{train,val,test}.mat (NetVLAD\n"
      "dbStruct), per-query nuisance CSVs and DIR/manifest.json. Same seed and preset give\n"
      "byte-identical output.");
  auto a = std::make_shared<SynthArgs>();
  synth::SynthOptions& o = a->options;
  CliOptions options(cmd);
  options.path(OptionDoc("out", "DIR", "output folder (created)").must_be_given(), o.out);
  options.text(OptionDoc("preset", "NAME",
                         "tiny (tests, seconds), demo (a few thousand images per split), "
                         "pitts30k (10,000 database + 7,000 queries per split, 640x480)",
                         synth::preset_names()),
               o.preset);
  options.integer(OptionDoc("seed", "S", "random seed of the city and the captures").at_least(0),
                  a->seed);
  // 0 in the fields: the preset's.
  options.integer(OptionDoc("size", "PX", "image width in pixels (height = 3/4 width)").at_least(1),
                  o.width);
  options.integer(OptionDoc("db", "N", "database images per split").at_least(1), o.db_per_split);
  options.integer(OptionDoc("queries", "N", "queries per split").at_least(1), o.queries_per_split);
  for (const char* name : {"--size", "--db", "--queries"})
    cmd.get_option(name)->default_str("the preset's");
  return [a] {
    synth::SynthOptions o = a->options;
    o.seed = uint64_t(a->seed);
    o.width = std::min(o.width, 1 << 20);
    return run_synth_command(o);
  };
}

}  // namespace stun::cli
