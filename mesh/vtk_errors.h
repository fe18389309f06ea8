// Internal to octomesh_mesh_io: turns the errors VTK objects report into one message instead of
// printed text, so that the VTK-based readers and writers can throw InputError. No VTK header
// here (vtkObject is only declared).
#pragma once

#include <memory>
#include <string>

class vtkCommand;
class vtkObject;

namespace octomesh::vtkio {

class VtkErrors {
 public:
  VtkErrors();
  ~VtkErrors();
  VtkErrors(const VtkErrors&) = delete;
  VtkErrors& operator=(const VtkErrors&) = delete;

  /// Collects `object`'s error and warning events (they are no longer printed).
  void watch(vtkObject* object);
  /// True once a watched object reported an error.
  bool failed() const;
  /// The first error message, on one line ("" if none).
  std::string message() const;
  /// The collecting observer, for APIs that take one (SetParserErrorObserver...).
  vtkCommand* observer() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace octomesh::vtkio
