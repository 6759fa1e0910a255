// stun synth: generate the synthetic city benchmark in the NetVLAD layout.

#include <cstdio>
#include <iostream>

#include "app/args.h"
#include "app/commands.h"
#include "app/terminal.h"
#include "core/synth/synth_job.h"
#include "core/util/error.h"

namespace stun::cli {

int cmd_synth(const Argv& argv) {
  Args a(
      "synth", "stun synth --out DIR [--preset tiny|demo|pitts30k] [--seed S] [--size PX]",
      "Generates the synthetic city: a procedural city of streets and buildings with their own\n"
      "facades, photographed along its streets (database: clear conditions, several headings per\n"
      "place) and at other positions under other conditions (queries: time of day, haze,\n"
      "season, occluding vehicles and pedestrians, blur, noise, exposure, JPEG; a share facing a\n"
      "close wall or a vehicle). Train, val and test cover disjoint parts of the city. Writes\n"
      "DIR/database/, DIR/queries/, DIR/structure/synthcity_{train,val,test}.mat (NetVLAD\n"
      "dbStruct), per-query nuisance CSVs and DIR/manifest.json. Same seed and preset give\n"
      "byte-identical output.",
      {{"out", "DIR", "output folder (created)"},
       {"preset", "NAME",
        "tiny (tests, seconds), demo (default, a few thousand images per split), "
        "pitts30k (10,000 database + 7,000 queries per split, 640x480)"},
       {"seed", "S", "random seed of the city and the captures (default 1)"},
       {"size", "PX", "image width in pixels (height = 3/4 width); default: the preset's"},
       {"db", "N", "database images per split (default: the preset's)"},
       {"queries", "N", "queries per split (default: the preset's)"}});
  if (!a.parse(argv)) return 0;
  synth::SynthOptions o;
  auto out = a.get("out");
  if (!out) throw StunError("stun synth: --out DIR is required");
  o.out = *out;
  o.preset = a.get_or("preset", "demo");
  const int64_t seed = a.get_int("seed", 1);
  if (seed < 0) throw StunError("--seed must be a non-negative integer");
  o.seed = uint64_t(seed);
  if (a.has("size")) {
    const int64_t size = a.get_int("size", 0);
    if (size <= 0)
      throw StunError("--size must be a positive number of pixels, got " + std::to_string(size));
    o.width = int(std::min<int64_t>(size, 1 << 20));
  }
  for (const char* opt : {"db", "queries"}) {
    if (a.has(opt) && a.get_int(opt, 0) <= 0) {
      throw StunError(std::string("--") + opt + " must be a positive count");
    }
  }
  o.db_per_split = a.get_int("db", 0);
  o.queries_per_split = a.get_int("queries", 0);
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

}  // namespace stun::cli
