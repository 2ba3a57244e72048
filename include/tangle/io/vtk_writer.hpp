#pragma once
/// @file
/// @brief ParaView output: VTK XML PolyData (.vtp) of fibres as polylines, and .pvd series.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

namespace tangle::io {

/// One named array of point data with 1 or 3 components per point.
struct PointArray {
    std::string name;
    int components = 1;
    std::vector<double> values; ///< points x components, point-major
};

/// Polylines with point data, written as an ASCII VTK XML PolyData file.
struct PolyData {
    std::vector<Vec3<double>> points;
    std::vector<std::vector<Index>> lines; ///< point indices of each polyline
    std::vector<PointArray> point_data;
};

namespace detail {

inline void open_for_writing(std::ofstream& out, const std::filesystem::path& path) {
    if (path.has_parent_path()) {
        std::error_code ec;
        std::filesystem::create_directories(path.parent_path(), ec);
        if (ec) {
            throw InvalidArgument(tangle::detail::concat(
                "io: output folder = ", path.parent_path().string(),
                ": expected a folder that "
                "can be created (",
                ec.message(), ")"));
        }
    }
    out.open(path, std::ios::out | std::ios::trunc);
    if (!out) {
        throw InvalidArgument(tangle::detail::concat(
            "io: output file = ", path.string(), ": expected a writable path"));
    }
    out.precision(17);
}

} // namespace detail

/// Writes @p data to @p path (.vtp). Throws InvalidArgument on an unwritable path or
/// inconsistent arrays. The file is written to a temporary name and renamed, so a reader never
/// sees a half-written file and an interrupted run leaves the previous one intact.
inline void write_vtp(const std::filesystem::path& path, const PolyData& data) {
    const auto n = static_cast<Index>(data.points.size());
    for (const auto& a : data.point_data) {
        require(
            static_cast<Index>(a.values.size()) == n * a.components,
            "write_vtp: size of point array " + a.name, a.values.size(), "points x components");
    }
    for (const auto& l : data.lines) {
        for (const Index i : l) {
            require(i >= 0 && i < n, "write_vtp: line point index", i, "0 <= index < points");
        }
    }
    const std::filesystem::path tmp = path.string() + ".tmp";
    {
        std::ofstream out;
        detail::open_for_writing(out, tmp);
        out << "<?xml version=\"1.0\"?>\n"
            << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
               "header_type=\"UInt64\">\n"
            << "  <PolyData>\n"
            << "    <Piece NumberOfPoints=\"" << n << "\" NumberOfVerts=\"0\" NumberOfLines=\""
            << data.lines.size() << "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
        out << "      <PointData>\n";
        for (const auto& a : data.point_data) {
            out << "        <DataArray type=\"Float64\" Name=\"" << a.name
                << "\" NumberOfComponents=\"" << a.components << "\" format=\"ascii\">\n";
            for (std::size_t i = 0; i < a.values.size(); ++i) {
                out << a.values[i] << ((i + 1) % 6 == 0 ? '\n' : ' ');
            }
            out << "\n        </DataArray>\n";
        }
        out << "      </PointData>\n";
        out << "      <Points>\n        <DataArray type=\"Float64\" NumberOfComponents=\"3\" "
               "format=\"ascii\">\n";
        for (const auto& p : data.points) {
            out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
        }
        out << "        </DataArray>\n      </Points>\n";
        out << "      <Lines>\n        <DataArray type=\"Int64\" Name=\"connectivity\" "
               "format=\"ascii\">\n";
        for (const auto& l : data.lines) {
            for (const Index i : l) {
                out << i << ' ';
            }
            out << '\n';
        }
        out << "        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" "
               "format=\"ascii\">\n";
        Index offset = 0;
        for (const auto& l : data.lines) {
            offset += static_cast<Index>(l.size());
            out << offset << ' ';
        }
        out << "\n        </DataArray>\n      </Lines>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";
        if (!out) {
            throw InvalidArgument(
                tangle::detail::concat("write_vtp: writing ", tmp.string(), " failed"));
        }
    }
    std::filesystem::rename(tmp, path);
}

/// A ParaView collection (.pvd) of time steps, rewritten after every added step so that an
/// interrupted run leaves a valid series of what it wrote.
class PvdSeries {
  public:
    /// @param path the .pvd file; data files go next to it.
    explicit PvdSeries(std::filesystem::path path) : m_path(std::move(path)) {}

    /// Writes @p data as <stem>_<index>.vtp and records it at @p time.
    void add(double time, const PolyData& data) {
        std::ostringstream name_stream;
        name_stream << m_path.stem().string() << '_' << std::setw(6) << std::setfill('0')
                    << m_entries.size() << ".vtp";
        const std::string name = name_stream.str();
        write_vtp(m_path.parent_path() / name, data);
        m_entries.push_back({time, name});
        rewrite();
    }

    /// Records the next data file as already written at @p time (a run resumed from a
    /// checkpoint takes over the frames it wrote before) and rewrites the index.
    void adopt(double time) {
        std::ostringstream name_stream;
        name_stream << m_path.stem().string() << '_' << std::setw(6) << std::setfill('0')
                    << m_entries.size() << ".vtp";
        m_entries.push_back({time, name_stream.str()});
        rewrite();
    }

    const std::filesystem::path& path() const noexcept { return m_path; }
    std::size_t size() const noexcept { return m_entries.size(); }

  private:
    void rewrite() const {
        const std::filesystem::path tmp = m_path.string() + ".tmp";
        {
            std::ofstream out;
            detail::open_for_writing(out, tmp);
            out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n"
                   "  <Collection>\n";
            for (const auto& e : m_entries) {
                out << "    <DataSet timestep=\"" << e.time << "\" part=\"0\" file=\"" << e.file
                    << "\"/>\n";
            }
            out << "  </Collection>\n</VTKFile>\n";
        }
        std::filesystem::rename(tmp, m_path);
    }

    struct Entry {
        double time;
        std::string file;
    };
    std::filesystem::path m_path;
    std::vector<Entry> m_entries;
};

/// Fibres of a configuration q as polylines through their nodes, with point data: radius,
/// displacement of the centre (q - reference), section vectors g1 and g2.
template<class Element>
PolyData fibres_polydata(
    const assembly::ElasticFibres<Element>& fibres, const Vector& q, const Vector& reference) {
    require(
        q.size() == fibres.dofs(), "fibres_polydata: configuration size", q.size(), "9 x nodes");
    PolyData d;
    PointArray radius{"radius", 1, {}};
    PointArray disp{"displacement", 3, {}};
    PointArray g1{"g1", 3, {}};
    PointArray g2{"g2", 3, {}};
    for (std::size_t f = 0; f < fibres.fibres(); ++f) {
        std::vector<Index> line;
        for (int n = 0; n < fibres.fibre(f).nodes(); ++n) {
            const Index i = fibres.dof(f, n, 0);
            line.push_back(static_cast<Index>(d.points.size()));
            d.points.emplace_back(q.segment<3>(i));
            radius.values.push_back(fibres.fibre(f).radius());
            for (int c = 0; c < 3; ++c) {
                disp.values.push_back(q[i + c] - reference[i + c]);
                g1.values.push_back(q[i + 3 + c]);
                g2.values.push_back(q[i + 6 + c]);
            }
        }
        d.lines.push_back(std::move(line));
    }
    d.point_data = {std::move(radius), std::move(disp), std::move(g1), std::move(g2)};
    return d;
}

} // namespace tangle::io
