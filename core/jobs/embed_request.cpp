// The embedding options, described once (core/util/options.h): `stun embed`
// and the GUI's embedding dialog bind to these. Torch-free.

#include "core/jobs/embed_job.h"

namespace stun {

void describe_embed_request(EmbedRequest& r, OptionSink& s) {
  using Doc = OptionDoc;
  s.path(
      Doc("data", "STRUCT_FILE|MSLS_DIR", "NetVLAD structure .mat of the split, or an MSLS folder")
          .must_be_given(),
      r.structure);
  s.texts(
      Doc("cities", "LIST", "MSLS cities to embed, comma separated (empty: every train_val city)"),
      r.cities);
  s.flag(Doc("keep-panoramas", "", "MSLS: keep the panoramas raw.csv marks (left out by default)"),
         r.keep_panoramas);
  s.path(Doc("db-root", "DIR", "database image root (empty: the dataset's database/ folder)"),
         r.db_root);
  s.path(Doc("q-root", "DIR", "query image root (empty: the dataset's queries/ folder)"), r.q_root);
  s.integer(Doc("mc-passes", "N",
                "stochastic passes for an MC Dropout model: mu is their mean, sigma^2 their "
                "per-dimension variance (the paper uses 40; the time grows linearly)")
                .in_range(1, 1000),
            r.mc_passes);
  s.path(Doc("out", "FILE", "run file to write").must_be_given(), r.out);
}

}  // namespace stun
