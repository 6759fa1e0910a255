#include "ui/charts/match_figure.h"

#include <QFontMetrics>
#include <QPainter>

#include <algorithm>
#include <cstdio>

#include "core/eval/histogram_spread.h"  // read_image
#include "core/util/error.h"
#include "ui/charts/gallery.h"
#include "ui/charts/style.h"

namespace stun::ui {

MatchPair match_pair(const std::string& query_path, const std::string& match_path,
                     const FeatureOptions& features, const MatchOptions& matching) {
  MatchPair p;
  p.query_path = query_path;
  p.match_path = match_path;
  try {
    p.query = extract_features(read_image(query_path), features);
    p.match = extract_features(read_image(match_path), features);
    p.verification = verify_pair(p.query, p.match, matching);
  } catch (const StunError& e) {
    p.error = QString::fromStdString(e.what());
  } catch (const cv::Exception& e) {
    p.error = QString::fromStdString(e.what());
  }
  return p;
}

FeatureOptions feature_options_from(const std::string& described) {
  FeatureOptions o;
  if (described.rfind("orb", 0) == 0) o.kind = FeatureKind::Orb;
  int most = 0;
  double up = 0;
  if (const auto at = described.find("at most ");
      at != std::string::npos && std::sscanf(described.c_str() + at, "at most %d", &most) == 1 &&
      most > 0)
    o.max_features = most;
  if (const auto at = described.find("upscale ");
      at != std::string::npos && std::sscanf(described.c_str() + at, "upscale %lf", &up) == 1 &&
      up > 0 && up <= 16)
    o.upscale = up;
  return o;
}

MatchOptions match_options_from(const std::string& described) {
  MatchOptions o;
  double ratio = 0, px = 0;
  if (std::sscanf(described.c_str(), "ratio %lf", &ratio) == 1 && ratio > 0 && ratio <= 1)
    o.ratio = ratio;
  if (described.find("homography") != std::string::npos) o.model = GeometricModel::Homography;
  if (const auto at = described.find("threshold ");
      at != std::string::npos && std::sscanf(described.c_str() + at, "threshold %lf", &px) == 1 &&
      px > 0)
    o.threshold_px = px;
  return o;
}

QImage draw_matches(const MatchPair& pair, bool show_rejected, const QString& title, int height) {
  const QImage a = load_image_file(pair.query_path), b = load_image_file(pair.match_path);
  const int gap = 12, caption = 46;
  auto width_of = [height](const QImage& img) {
    return img.isNull() ? height * 4 / 3
                        : std::max(1, img.width() * height / std::max(1, img.height()));
  };
  const int wa = width_of(a), wb = width_of(b);
  QImage out(wa + gap + wb, height + caption, QImage::Format_RGB32);
  out.fill(Qt::white);
  QPainter p(&out);
  p.setRenderHint(QPainter::Antialiasing, true);
  p.setRenderHint(QPainter::SmoothPixmapTransform, true);
  const QRect ra(0, 0, wa, height), rb(wa + gap, 0, wb, height);
  for (const auto& [img, r] : {std::pair{&a, ra}, {&b, rb}}) {
    if (img->isNull()) {
      p.fillRect(r, QColor(238, 238, 238));
      p.setPen(kInkColour);
      p.drawText(r, Qt::AlignCenter, QObject::tr("image missing"));
    } else {
      p.drawImage(r, *img);
    }
  }
  // A feature's position at the extraction's resolution, in the figure.
  auto place = [](const LocalFeatures& f, int i, const QRect& r) {
    const double sx = double(r.width()) / (f.width * f.scale),
                 sy = double(r.height()) / (f.height * f.scale);
    return QPointF(r.left() + f.points.at<float>(i, 0) * sx,
                   r.top() + f.points.at<float>(i, 1) * sy);
  };
  const PairVerification& v = pair.verification;
  const bool drawable = pair.error.isEmpty() && !a.isNull() && !b.isNull();
  if (drawable) {
    // The rejected first, faint, so the inliers stay on top.
    for (int pass = 0; pass < 2; ++pass) {
      for (size_t k = 0; k < v.matches.size(); ++k) {
        const bool in = k < v.inlier.size() && v.inlier[k];
        if (in != (pass == 1) || (!in && !show_rejected)) continue;
        QColor c = in ? kCorrectColour : QColor(120, 120, 120);
        c.setAlpha(in ? 210 : 70);
        p.setPen(QPen(c, in ? 1.4 : 0.8));
        const QPointF qa = place(pair.query, v.matches[k].first, ra),
                      qb = place(pair.match, v.matches[k].second, rb);
        p.drawLine(qa, qb);
        if (in) {
          p.drawEllipse(qa, 2.2, 2.2);
          p.drawEllipse(qb, 2.2, 2.2);
        }
      }
    }
  }
  QString text = title + "\n";
  if (!pair.error.isEmpty())
    text += shown_text(pair.error.toStdString());
  else
    text += QObject::tr("%1 inliers of %2 ratio-test matches (features: %3 and %4)%5")
                .arg(v.inliers)
                .arg(v.matches.size())
                .arg(pair.query.size())
                .arg(pair.match.size())
                .arg(show_rejected ? QObject::tr("; rejected matches faint") : QString());
  p.setPen(kInkColour);
  p.drawText(QRect(4, height + 4, out.width() - 8, caption - 6), Qt::AlignLeft | Qt::AlignTop,
             text);
  return out;
}

}  // namespace stun::ui
