#include "dem/pipeline/xdmf.hpp"

#include <cstdio>
#include <exception>
#include <filesystem>
#include <stdexcept>

#include "dem/pipeline/atomic_file.hpp"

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

// One HDF5 data item; number type and precision must match how checkpoint.cpp stores the
// dataset (IEEE F64LE doubles, U8LE kinds), or readers misinterpret the bytes.
std::string data_item(const std::string& file, const std::string& dataset,
                      const std::string& dimensions, const char* number_type, int precision) {
  return "        <DataItem Format=\"HDF\" Dimensions=\"" + dimensions + "\" NumberType=\"" +
         number_type + "\" Precision=\"" + std::to_string(precision) + "\">" + file + ":" +
         dataset + "</DataItem>\n";
}

std::string attribute(const std::string& name, const char* type, const std::string& item) {
  return "      <Attribute Name=\"" + name + "\" AttributeType=\"" + type +
         "\" Center=\"Node\">\n" + item + "      </Attribute>\n";
}

}  // namespace

std::string xdmf_sidecar_path(const std::string& h5_path) {
  return std::filesystem::path(h5_path).replace_extension(".xmf").string();
}

std::string xdmf_sidecar_text(const std::string& h5_file_name, size_t n_particles) {
  const std::string file = xml_escaped(h5_file_name);
  const std::string n = std::to_string(n_particles);
  const std::string n3 = n + " 3";
  return "<?xml version=\"1.0\" ?>\n"
         "<Xdmf xmlns:xi=\"http://www.w3.org/2001/XInclude\" Version=\"3.0\">\n"
         "  <Domain>\n"
         "    <Grid Name=\"particles\" GridType=\"Uniform\">\n"
         "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" +
         n + "\" NodesPerElement=\"1\"/>\n" + "      <Geometry GeometryType=\"XYZ\">\n" +
         data_item(file, "/particles/position", n3, "Float", 8) + "      </Geometry>\n" +
         attribute("radius", "Scalar", data_item(file, "/particles/radius", n, "Float", 8)) +
         attribute("kind", "Scalar", data_item(file, "/particles/kind", n, "UChar", 1)) +
         attribute("velocity", "Vector", data_item(file, "/particles/velocity", n3, "Float", 8)) +
         attribute("angular_velocity", "Vector",
                   data_item(file, "/particles/angular_velocity", n3, "Float", 8)) +
         "    </Grid>\n"
         "  </Domain>\n"
         "</Xdmf>\n";
}

void write_xdmf_sidecar(const std::string& h5_path, size_t n_particles) {
  const std::string file_name = std::filesystem::path(h5_path).filename().string();
  const std::string sidecar = xdmf_sidecar_path(h5_path);
  // A checkpoint named "*.xmf" would be replaced by its own sidecar.
  if (sidecar == h5_path)
    throw std::runtime_error(h5_path + ": the checkpoint has the sidecar's name (.xmf)");
  write_text_atomically(sidecar, xdmf_sidecar_text(file_name, n_particles));
}

bool write_xdmf_sidecar_or_warn(const std::string& h5_path, size_t n_particles,
                                const std::string& program) {
  try {
    write_xdmf_sidecar(h5_path, n_particles);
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
