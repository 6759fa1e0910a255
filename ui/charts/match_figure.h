#pragma once
// The local-feature matches between a query and one of its matches, drawn
// once for the GUI's match window and the report: the two images side by
// side at one height, each ratio-test match a line from the query's
// feature to the match's, the fit's inliers in the correct-match colour and
// the rest faint (or hidden), the counts in the caption.

#include <QImage>
#include <QString>

#include <string>

#include "core/verify/local_features.h"

namespace stun::ui {

struct MatchPair {
  std::string query_path, match_path;
  LocalFeatures query, match;
  PairVerification verification;
  QString error;  // why it could not be computed (an image missing), else empty
};

// Features of both images (read from their files) and the fit, with the
// given settings. Never throws: a missing or undecodable image is `error`.
MatchPair match_pair(const std::string& query_path, const std::string& match_path,
                     const FeatureOptions& features, const MatchOptions& matching);

// The settings a stored verification describes (VerificationRecord's
// `features` and `matching` texts): the kind, the upscaling and the model;
// the rest as the defaults. Unknown text gives the defaults.
FeatureOptions feature_options_from(const std::string& described);
MatchOptions match_options_from(const std::string& described);

// The figure: `height` pixels for the images, the caption under them.
// `title` (the query and the match's rank) heads the caption.
QImage draw_matches(const MatchPair& pair, bool show_rejected, const QString& title,
                    int height = 360);

}  // namespace stun::ui
