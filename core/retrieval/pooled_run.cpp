#include "core/retrieval/pooled_run.h"

#include <algorithm>
#include <map>
#include <set>

#include "core/util/error.h"

namespace stun {

namespace {

template <class T>
Matrix<T> rows_of(const Matrix<T>& m, const std::vector<int64_t>& rows) {
  if (m.cols == 0 || m.rows == 0) return Matrix<T>(m.rows == 0 ? 0 : int64_t(rows.size()), m.cols);
  Matrix<T> out(int64_t(rows.size()), m.cols);
  for (size_t i = 0; i < rows.size(); ++i) {
    std::copy_n(m.data.data() + rows[i] * m.cols, m.cols, out.data.data() + int64_t(i) * m.cols);
  }
  return out;
}

template <class T>
void append_rows(Matrix<T>& to, const Matrix<T>& from) {
  if (to.rows == 0 && to.data.empty()) {
    to = from;
    return;
  }
  to.data.append(from.data.begin(), from.data.end());
  to.rows += from.rows;
}

// Attributes every city has with the same kind, concatenated; plus "city".
std::vector<Attribute> pool_attributes(const std::vector<std::pair<std::string, RunFile>>& cities,
                                       bool queries) {
  auto list_of = [&](const RunFile& r) -> const std::vector<Attribute>& {
    return queries ? r.dataset.q_attributes : r.dataset.db_attributes;
  };
  std::vector<Attribute> out;
  for (const Attribute& a : list_of(cities.front().second)) {
    if (a.name == kCityAttribute) continue;
    bool everywhere = true;
    for (const auto& c : cities) {
      const Attribute* b = find_attribute(list_of(c.second), a.name);
      everywhere = everywhere && b && b->kind == a.kind;
    }
    if (!everywhere) continue;
    Attribute p{a.name, a.kind, {}, {}};
    for (const auto& c : cities) {
      const Attribute* b = find_attribute(list_of(c.second), a.name);
      p.numbers.insert(p.numbers.end(), b->numbers.begin(), b->numbers.end());
      p.labels.insert(p.labels.end(), b->labels.begin(), b->labels.end());
    }
    out.push_back(std::move(p));
  }
  Attribute city{kCityAttribute, Attribute::Kind::Text, {}, {}};
  for (const auto& c : cities) {
    const size_t n = queries ? c.second.dataset.q_images.size() : c.second.dataset.db_images.size();
    city.labels.insert(city.labels.end(), n, c.first);
  }
  out.push_back(std::move(city));
  return out;
}

}  // namespace

std::optional<Partition> partition_of(const PlaceDataset& d) {
  const Attribute* qa = find_attribute(d.q_attributes, kCityAttribute);
  const Attribute* da = find_attribute(d.db_attributes, kCityAttribute);
  if (!qa && !da) return std::nullopt;
  if (!qa || !da || !qa->is_text() || !da->is_text()) {
    throw StunError(d.name +
                    ": the attribute 'city' must be text on both the database and the "
                    "queries (it partitions a pooled run)");
  }
  Partition p;
  std::map<std::string, size_t> index;
  auto group = [&](const std::string& name) {
    auto it = index.find(name);
    if (it != index.end()) return it->second;
    index[name] = p.names.size();
    p.names.push_back(name);
    p.db.emplace_back();
    p.q.emplace_back();
    return p.names.size() - 1;
  };
  for (size_t i = 0; i < da->labels.size(); ++i) p.db[group(da->labels[i])].push_back(int64_t(i));
  for (size_t i = 0; i < qa->labels.size(); ++i) p.q[group(qa->labels[i])].push_back(int64_t(i));
  for (size_t g = 0; g < p.names.size(); ++g) {
    if (p.db[g].empty() && !p.q[g].empty()) {
      throw StunError(d.name + ": city '" + p.names[g] + "' has " + std::to_string(p.q[g].size()) +
                      " queries but no database images");
    }
  }
  if (p.names.size() < 2) return std::nullopt;
  return p;
}

RunFile pool_runs(const std::vector<std::pair<std::string, RunFile>>& cities) {
  if (cities.empty()) throw StunError("no cities to pool");
  if (cities.size() == 1) return cities.front().second;
  std::set<std::string> seen;
  for (const auto& c : cities) {
    if (!seen.insert(c.first).second) throw StunError("city '" + c.first + "' is given twice");
  }
  const RunFile& first = cities.front().second;
  RunFile out;
  out.tool = first.tool;
  out.radius_m = first.radius_m;
  PlaceDataset& d = out.dataset;
  d = first.dataset;
  std::string names;
  for (const auto& c : cities) names += (names.empty() ? "" : "+") + c.first;
  d.split = names;
  d.db_images.clear();
  d.q_images.clear();
  d.utm_db = MatrixD(0, 2);
  d.utm_q = MatrixD(0, 2);
  out.positives = Positives{};
  out.methods = first.methods;
  for (auto& m : out.methods) {
    m.db_mu = MatrixF(0, m.db_mu.cols);
    m.q_mu = MatrixF(0, m.q_mu.cols);
    m.db_sigma_sq = MatrixF(0, m.db_sigma_sq.cols);
    m.q_sigma_sq = MatrixF(0, m.q_sigma_sq.cols);
    m.retrieval = Retrieval{MatrixI64(0, m.retrieval.k()), MatrixF(0, m.retrieval.k())};
    m.q_u.clear();
  }
  int64_t db_offset = 0;
  for (const auto& [city, run] : cities) {
    const PlaceDataset& c = run.dataset;
    if (run.methods.size() != out.methods.size()) {
      throw StunError("city '" + city + "' has " + std::to_string(run.methods.size()) +
                      " methods, city '" + cities.front().first + "' has " +
                      std::to_string(out.methods.size()));
    }
    if (run.radius_m != out.radius_m) {
      throw StunError("city '" + city + "' was evaluated at a different radius");
    }
    d.db_images.insert(d.db_images.end(), c.db_images.begin(), c.db_images.end());
    d.q_images.insert(d.q_images.end(), c.q_images.begin(), c.q_images.end());
    append_rows(d.utm_db, c.utm_db);
    append_rows(d.utm_q, c.utm_q);
    for (int64_t q = 0; q < run.positives.num_queries(); ++q) {
      for (const int64_t* p = run.positives.begin(q); p != run.positives.end(q); ++p) {
        out.positives.indices.push_back(*p + db_offset);
      }
      out.positives.offsets.push_back(int64_t(out.positives.indices.size()));
    }
    for (size_t i = 0; i < run.methods.size(); ++i) {
      const MethodRecord& from = run.methods[i];
      MethodRecord& to = out.methods[i];
      if (from.name != to.name || from.kind != to.kind || from.dim != to.dim ||
          from.sigma_dim != to.sigma_dim || from.db_sigma_sq.cols != to.db_sigma_sq.cols ||
          from.retrieval.k() != to.retrieval.k()) {
        throw StunError("city '" + city + "': method '" + from.name +
                        "' does not match the first city's method '" + to.name +
                        "' (name, kind, dimensions and retrieval depth must agree)");
      }
      append_rows(to.db_mu, from.db_mu);
      append_rows(to.q_mu, from.q_mu);
      append_rows(to.db_sigma_sq, from.db_sigma_sq);
      append_rows(to.q_sigma_sq, from.q_sigma_sq);
      MatrixI64 preds = from.retrieval.preds;
      for (auto& v : preds.data) v += db_offset;
      append_rows(to.retrieval.preds, preds);
      append_rows(to.retrieval.dists, from.retrieval.dists);
      to.q_u.insert(to.q_u.end(), from.q_u.begin(), from.q_u.end());
    }
    db_offset += c.num_db();
  }
  d.q_attributes = pool_attributes(cities, true);
  d.db_attributes = pool_attributes(cities, false);
  validate_run(out, "the pooled run of " + names);
  return out;
}

RunFile city_run(const RunFile& pooled, const Partition& p, size_t g) {
  const std::vector<int64_t>& dbs = p.db.at(g);
  const std::vector<int64_t>& qs = p.q.at(g);
  std::vector<int64_t> local(size_t(pooled.dataset.num_db()), -1);
  for (size_t i = 0; i < dbs.size(); ++i) local[size_t(dbs[i])] = int64_t(i);
  RunFile out;
  out.created = pooled.created;
  out.tool = pooled.tool;
  out.radius_m = pooled.radius_m;
  out.training = pooled.training;
  PlaceDataset& d = out.dataset;
  const PlaceDataset& s = pooled.dataset;
  // The pooled dataset without the other cities' images (drop_images keeps
  // names, positions and attributes together), less the partition itself.
  d = s;
  d.split = p.names[g];
  std::vector<bool> drop_db(size_t(s.num_db()), true), drop_q(size_t(s.num_queries()), true);
  for (int64_t i : dbs) drop_db[size_t(i)] = false;
  for (int64_t i : qs) drop_q[size_t(i)] = false;
  drop_images(d, drop_db, drop_q);
  for (auto* list : {&d.db_attributes, &d.q_attributes}) {
    list->erase(std::remove_if(list->begin(), list->end(),
                               [](const Attribute& a) { return a.name == kCityAttribute; }),
                list->end());
  }
  auto to_local = [&](int64_t db, int64_t q) {
    const int64_t l = db >= 0 && db < int64_t(local.size()) ? local[size_t(db)] : -1;
    if (l < 0) {
      throw StunError("query '" + s.q_images[size_t(q)] + "' of city '" + p.names[g] +
                      "' retrieves or has as a positive database image " + std::to_string(db) +
                      ", which is not in its city");
    }
    return l;
  };
  for (int64_t q : qs) {
    for (const int64_t* it = pooled.positives.begin(q); it != pooled.positives.end(q); ++it) {
      out.positives.indices.push_back(to_local(*it, q));
    }
    out.positives.offsets.push_back(int64_t(out.positives.indices.size()));
  }
  for (const MethodRecord& m : pooled.methods) {
    MethodRecord c = m;
    c.db_mu = rows_of(m.db_mu, dbs);
    c.q_mu = rows_of(m.q_mu, qs);
    c.db_sigma_sq = rows_of(m.db_sigma_sq, dbs);
    c.q_sigma_sq = rows_of(m.q_sigma_sq, qs);
    c.retrieval.preds = rows_of(m.retrieval.preds, qs);
    c.retrieval.dists = rows_of(m.retrieval.dists, qs);
    for (size_t i = 0; i < qs.size(); ++i) {
      for (int64_t k = 0; k < c.retrieval.preds.cols; ++k) {
        int64_t& v = c.retrieval.preds(int64_t(i), k);
        v = to_local(v, qs[i]);
      }
    }
    c.q_u.clear();
    for (int64_t q : qs) {
      if (!m.q_u.empty()) c.q_u.push_back(m.q_u[size_t(q)]);
    }
    out.methods.push_back(std::move(c));
  }
  return out;
}

RunFile query_slice(const RunFile& run, const std::vector<int64_t>& queries) {
  const int64_t nq = run.dataset.num_queries();
  std::vector<bool> drop(size_t(nq), true);
  for (int64_t q : queries) {
    if (q < 0 || q >= nq)
      throw StunError("query slice: query " + std::to_string(q) + " is out of range (the run has " +
                      std::to_string(nq) + " queries)");
    if (!drop[size_t(q)])
      throw StunError("query slice: query " + std::to_string(q) + " is given twice");
    drop[size_t(q)] = false;
  }
  RunFile out;
  out.created = run.created;
  out.tool = run.tool;
  out.radius_m = run.radius_m;
  out.training = run.training;
  out.dataset = run.dataset;
  // drop_images keeps names, positions and attribute values together, but
  // in index order: reorder when `queries` is not sorted.
  const bool sorted = std::is_sorted(queries.begin(), queries.end());
  if (sorted) {
    drop_images(out.dataset, {}, drop);
  } else {
    PlaceDataset& d = out.dataset;
    const PlaceDataset& s = run.dataset;
    d.q_images.clear();
    for (int64_t q : queries) d.q_images.push_back(s.q_images[size_t(q)]);
    d.utm_q = rows_of(s.utm_q, queries);
    for (Attribute& a : d.q_attributes) {
      const Attribute* from = find_attribute(s.q_attributes, a.name);
      if (a.is_text()) {
        a.labels.clear();
        for (int64_t q : queries) a.labels.push_back(from->labels[size_t(q)]);
      } else {
        a.numbers.clear();
        for (int64_t q : queries) a.numbers.push_back(from->numbers[size_t(q)]);
      }
    }
  }
  for (int64_t q : queries) {
    for (const int64_t* it = run.positives.begin(q); it != run.positives.end(q); ++it)
      out.positives.indices.push_back(*it);
    out.positives.offsets.push_back(int64_t(out.positives.indices.size()));
  }
  for (const MethodRecord& m : run.methods) {
    MethodRecord c = m;
    c.q_mu = rows_of(m.q_mu, queries);
    c.q_sigma_sq = rows_of(m.q_sigma_sq, queries);
    c.retrieval.preds = rows_of(m.retrieval.preds, queries);
    c.retrieval.dists = rows_of(m.retrieval.dists, queries);
    c.q_u.clear();
    if (!m.q_u.empty())
      for (int64_t q : queries) c.q_u.push_back(m.q_u[size_t(q)]);
    out.methods.push_back(std::move(c));
  }
  return out;
}

Positives partitioned_positives(const PlaceDataset& d, const std::optional<Partition>& p,
                                double radius_m, const JobContext& ctx) {
  if (!p) return positives_within_radius(d.utm_db, d.utm_q, radius_m, ctx);
  std::vector<std::vector<int64_t>> per_query(size_t(d.num_queries()));
  for (size_t g = 0; g < p->names.size(); ++g) {
    if (p->q[g].empty()) continue;
    const Positives local = positives_within_radius(rows_of(d.utm_db, p->db[g]),
                                                    rows_of(d.utm_q, p->q[g]), radius_m, ctx);
    for (size_t i = 0; i < p->q[g].size(); ++i) {
      auto& out = per_query[size_t(p->q[g][i])];
      for (const int64_t* it = local.begin(int64_t(i)); it != local.end(int64_t(i)); ++it) {
        out.push_back(p->db[g][size_t(*it)]);
      }
      std::sort(out.begin(), out.end());
    }
  }
  Positives out;
  for (const auto& v : per_query) {
    out.indices.insert(out.indices.end(), v.begin(), v.end());
    out.offsets.push_back(int64_t(out.indices.size()));
  }
  return out;
}

Retrieval partitioned_knn(const MatrixF& db, const MatrixF& q, const KnnOptions& opt,
                          const std::optional<Partition>& p, const JobContext& ctx) {
  if (!p) return knn_search(db, q, opt, ctx);
  KnnOptions ko = opt;
  for (size_t g = 0; g < p->names.size(); ++g) {
    if (!p->q[g].empty()) ko.k = std::min<int64_t>(ko.k, int64_t(p->db[g].size()));
  }
  Retrieval out{MatrixI64(q.rows, ko.k), MatrixF(q.rows, ko.k)};
  for (size_t g = 0; g < p->names.size(); ++g) {
    if (p->q[g].empty()) continue;
    const Retrieval local = knn_search(rows_of(db, p->db[g]), rows_of(q, p->q[g]), ko, ctx);
    for (size_t i = 0; i < p->q[g].size(); ++i) {
      const int64_t row = p->q[g][i];
      for (int64_t k = 0; k < ko.k; ++k) {
        out.preds(row, k) = p->db[g][size_t(local.preds(int64_t(i), k))];
        out.dists(row, k) = local.dists(int64_t(i), k);
      }
    }
  }
  return out;
}

}  // namespace stun
