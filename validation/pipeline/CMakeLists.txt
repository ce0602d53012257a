# The `validate` pipeline links every model: only built with the FEM.
add_library(demfem_validate_pipeline pipeline.cpp stages.cpp sweep.cpp crops.cpp properties_stage.cpp fracture.cpp stability.cpp)
target_include_directories(demfem_validate_pipeline PUBLIC .)
target_link_libraries(demfem_validate_pipeline PUBLIC demfem_validation PRIVATE demfem_dem demfem_fem demfem_tets demfem_properties OpenMP::OpenMP_CXX)
demfem_warnings(demfem_validate_pipeline)
