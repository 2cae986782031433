#include "dem/pipeline/formats/xdmf.hpp"

#include <cstdio>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <type_traits>

#include "dem/pipeline/formats/atomic_file.hpp"

namespace dem::pipeline {

namespace {

std::string xml_escaped(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string dimensions(size_t rows) {
  return std::to_string(rows);
}

std::string dimensions(size_t rows, size_t columns) {
  return std::to_string(rows) + " " + std::to_string(columns);
}

// One HDF5 data item; number type and precision must match how checkpoint.cpp stores the
// dataset (IEEE F64LE doubles, U8LE kinds, U64LE ids read as Int 8, the same bytes below 2^63),
// or readers misinterpret the bytes.
std::string hdf_item(const std::string& file, const std::string& dataset, const std::string& dims,
                     const char* number_type, int precision) {
  return "          <DataItem Format=\"HDF\" Dimensions=\"" + dims + "\" NumberType=\"" +
         number_type + "\" Precision=\"" + std::to_string(precision) + "\">" + file + ":" +
         dataset + "</DataItem>\n";
}

// One inline data item; `rows` is its text, one row per line. The values start on a line of
// their own, so that an empty item still has text (meshio cannot read one without).
std::string xml_item(const std::string& dims, const char* number_type, int precision,
                     const std::string& rows) {
  return "          <DataItem Format=\"XML\" Dimensions=\"" + dims + "\" NumberType=\"" +
         number_type + "\" Precision=\"" + std::to_string(precision) + "\">\n" + rows +
         "          </DataItem>\n";
}

std::string attribute(const std::string& name, const char* type, const char* center,
                      const std::string& item) {
  return "        <Attribute Name=\"" + name + "\" AttributeType=\"" + type + "\" Center=\"" +
         center + "\">\n" + item + "        </Attribute>\n";
}

void append_double(std::string& out, double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", value);
  out += text;
}

void append_point(std::string& out, const Vec3& x) {
  append_double(out, x.x());
  out += ' ';
  append_double(out, x.y());
  out += ' ';
  append_double(out, x.z());
  out += '\n';
}

// One value per contact, one per line.
template <class Value>
std::string column(const std::vector<ContactLine>& contacts, Value value) {
  std::string out;
  for (const ContactLine& line : contacts) {
    const auto v = value(line);
    if constexpr (std::is_floating_point_v<decltype(v)>) {
      append_double(out, v);
    } else {
      out += std::to_string(v);
    }
    out += '\n';
  }
  return out;
}

std::string particle_grid(const std::string& file, size_t n_particles) {
  // Polyvertex needs no connectivity in XDMF, but meshio reads none without it.
  std::string vertices;
  for (size_t i = 0; i < n_particles; ++i) vertices += std::to_string(i) + '\n';
  const std::string n = dimensions(n_particles), n3 = dimensions(n_particles, 3);
  return "      <Grid Name=\"particles\" GridType=\"Uniform\">\n"
         "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" +
         n + "\" NodesPerElement=\"1\">\n" +
         xml_item(dimensions(n_particles, 1), "Int", 4, vertices) +
         "        </Topology>\n"
         "        <Geometry GeometryType=\"XYZ\">\n" +
         hdf_item(file, "/particles/position", n3, "Float", 8) + "        </Geometry>\n" +
         attribute("radius", "Scalar", "Node", hdf_item(file, "/particles/radius", n, "Float", 8)) +
         attribute("kind", "Scalar", "Node", hdf_item(file, "/particles/kind", n, "UChar", 1)) +
         attribute("id", "Scalar", "Node", hdf_item(file, "/particles/id", n, "Int", 8)) +
         attribute("velocity", "Vector", "Node",
                   hdf_item(file, "/particles/velocity", n3, "Float", 8)) +
         attribute("angular_velocity", "Vector", "Node",
                   hdf_item(file, "/particles/angular_velocity", n3, "Float", 8)) +
         "      </Grid>\n";
}

std::string contact_grid(const std::vector<ContactLine>& contacts) {
  const size_t m = contacts.size();
  std::string connectivity, points;
  for (size_t k = 0; k < m; ++k) {
    connectivity += std::to_string(2 * k) + ' ' + std::to_string(2 * k + 1) + '\n';
    append_point(points, contacts[k].from);
    append_point(points, contacts[k].to);
  }
  const std::string per_contact = dimensions(m);
  const auto cell_scalar = [&](const char* name, const char* type, int precision,
                               const std::string& rows) {
    return attribute(name, "Scalar", "Cell", xml_item(per_contact, type, precision, rows));
  };
  return "      <Grid Name=\"contacts\" GridType=\"Uniform\">\n"
         "        <Topology TopologyType=\"Polyline\" NumberOfElements=\"" +
         std::to_string(m) + "\" NodesPerElement=\"2\">\n" +
         xml_item(dimensions(m, 2), "Int", 4, connectivity) +
         "        </Topology>\n"
         "        <Geometry GeometryType=\"XYZ\">\n" +
         xml_item(dimensions(2 * m, 3), "Float", 8, points) + "        </Geometry>\n" +
         cell_scalar("normal_force", "Float", 8,
                     column(contacts, [](const ContactLine& c) { return c.normal_force; })) +
         cell_scalar("shear_force", "Float", 8,
                     column(contacts, [](const ContactLine& c) { return c.shear_force; })) +
         cell_scalar(
             "sliding", "Int", 4,
             column(contacts, [](const ContactLine& c) { return static_cast<int>(c.sliding); })) +
         cell_scalar(
             "rolling_slip", "Int", 4,
             column(contacts,
                    [](const ContactLine& c) { return static_cast<int>(c.rolling_slip); })) +
         cell_scalar("id1", "Int", 8,
                     column(contacts, [](const ContactLine& c) { return c.id1; })) +
         cell_scalar("id2", "Int", 8,
                     column(contacts, [](const ContactLine& c) { return c.id2; })) +
         "      </Grid>\n";
}

}  // namespace

std::string xdmf_sidecar_path(const std::string& h5_path) {
  return std::filesystem::path(h5_path).replace_extension(".xmf").string();
}

std::string xdmf_sidecar_text(const std::string& h5_file_name, size_t n_particles,
                              const std::vector<ContactLine>& contacts) {
  return "<?xml version=\"1.0\" ?>\n"
         "<Xdmf xmlns:xi=\"http://www.w3.org/2001/XInclude\" Version=\"3.0\">\n"
         "  <Domain>\n"
         "    <Grid Name=\"checkpoint\" GridType=\"Collection\" CollectionType=\"Spatial\">\n" +
         particle_grid(xml_escaped(h5_file_name), n_particles) + contact_grid(contacts) +
         "    </Grid>\n"
         "  </Domain>\n"
         "</Xdmf>\n";
}

void write_xdmf_sidecar(const std::string& h5_path, size_t n_particles,
                        const std::vector<ContactLine>& contacts) {
  const std::string file_name = std::filesystem::path(h5_path).filename().string();
  const std::string sidecar = xdmf_sidecar_path(h5_path);
  // A checkpoint named "*.xmf" would be replaced by its own sidecar.
  if (sidecar == h5_path)
    throw std::runtime_error(h5_path + ": the checkpoint has the sidecar's name (.xmf)");
  write_text_atomically(sidecar, xdmf_sidecar_text(file_name, n_particles, contacts));
}

bool write_xdmf_sidecar_or_warn(const std::string& h5_path, const dem::System& state,
                                const std::string& program) {
  try {
    write_xdmf_sidecar(h5_path, state.particles.size(), grain_contact_lines(state));
    return true;
  } catch (const std::exception& e) {
    std::string message = e.what();
    for (char& c : message)
      if (c == '\n' || c == '\r') c = ' ';
    std::fprintf(stderr, "%s: warning: no XDMF sidecar for %s: %s\n", program.c_str(),
                 h5_path.c_str(), message.c_str());
    return false;
  }
}

}  // namespace dem::pipeline
