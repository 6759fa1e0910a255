#pragma once
// Dataset images for the views, decoded on a thread pool and kept in a
// bounded cache (QCache, cost = bytes), so scrolling thousands of queries
// never blocks the window. image() answers from the cache or starts a load
// and returns a null image; loaded() tells when it arrives.

#include <QCache>
#include <QImage>
#include <QObject>
#include <QSet>
#include <QSize>
#include <QString>
#include <QThreadPool>

namespace stun::ui {

class ImageCache : public QObject {
  Q_OBJECT
 public:
  // `max_bytes` bounds the decoded images kept; `max_side` the longest side
  // of the thumbnails stored (0 keeps full resolution).
  explicit ImageCache(qint64 max_bytes = 256ll << 20, int max_side = 480,
                      QObject* parent = nullptr);
  ~ImageCache() override;

  // Cached image of `path`; null while it loads (then loaded(path) is
  // emitted) or when the file is missing (then failed(path)).
  QImage image(const QString& path);
  // Whether `path` is known to be missing or undecodable.
  bool is_missing(const QString& path) const { return missing_.contains(path); }
  // Blocks until every started load has finished (tests, screenshots).
  void wait_for_loads();
  int cached_count() const { return cache_.count(); }

  // Reads one image at full resolution on the calling thread (the viewer).
  static QImage load_full(const QString& path);

 Q_SIGNALS:
  void loaded(const QString& path);
  void failed(const QString& path);

 private:
  void deliver(const QString& path, const QImage& image);

  QCache<QString, QImage> cache_;
  QSet<QString> pending_, missing_;
  QThreadPool pool_;
  int max_side_;
};

}  // namespace stun::ui
