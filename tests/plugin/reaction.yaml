# a case of the plug-in's problem type with the plug-in's element
problem: reaction
mesh: {generate: triangles, levels: 3}
element: p1_copy
exact: sin(x) * exp(y)
c: 10
output: {png: false}
