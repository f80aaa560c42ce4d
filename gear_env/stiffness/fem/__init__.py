"""A finite-element reference for the mesh stiffness (the optional ``[fem]`` extra).

Each gear's whole body (every tooth, the generated fillets, the bore clamped) meshed by
gmsh and solved in plane stress or plane strain with quadratic triangles by scikit-fem;
a Hertzian pressure strip on the flank loads it along the line of action. It shares
nothing with the potential-energy integrals of :mod:`gear_env.stiffness.potential_energy`
but the generated tooth form, and checks them (docs/model.md, "A finite-element
reference").
"""
