#include "mesh/vtk_errors.h"

#include <vtkCommand.h>
#include <vtkObject.h>
#include <vtkSmartPointer.h>

namespace octomesh::vtkio {
namespace {

class Collector : public vtkCommand {
 public:
  static Collector* New() { return new Collector; }
  void Execute(vtkObject*, unsigned long event, void* data) override {
    if (event != vtkCommand::ErrorEvent || data == nullptr || !first.empty()) return;
    std::string text(static_cast<const char*>(data));
    // VTK messages span lines ("ERROR: In file, line N\nclass (ptr): text"); keep the text.
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    const size_t colon = text.find("): ");
    if (colon != std::string::npos) text = text.substr(colon + 3);
    for (char& c : text) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    first = text.empty() ? "unknown VTK error" : text;
  }
  std::string first;
};

}  // namespace

struct VtkErrors::Impl {
  vtkSmartPointer<Collector> collector = vtkSmartPointer<Collector>::New();
};

VtkErrors::VtkErrors() : impl_(std::make_unique<Impl>()) {}
VtkErrors::~VtkErrors() = default;

void VtkErrors::watch(vtkObject* object) {
  object->AddObserver(vtkCommand::ErrorEvent, impl_->collector);
  object->AddObserver(vtkCommand::WarningEvent, impl_->collector);
}

bool VtkErrors::failed() const { return !impl_->collector->first.empty(); }

std::string VtkErrors::message() const { return impl_->collector->first; }

vtkCommand* VtkErrors::observer() const { return impl_->collector.Get(); }

}  // namespace octomesh::vtkio
