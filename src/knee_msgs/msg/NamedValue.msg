# A named scalar with its unit, for results whose set of outputs is configuration.
string name
float64 value                     # [the unit given in `unit`]
string unit                       # SI unit symbol, e.g. "m", "rad", "N", "1"
