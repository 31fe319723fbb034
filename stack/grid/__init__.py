"""Grid localization methods: the belief is a probability per state (x, y, heading) on a
regular lattice over the map.

| module | one job |
|---|---|
| `markov` | full grid Markov localization (Fox), method `markov`: paper 000's cost baseline |
| `beam_model` | full Markov's beam model: the beams it uses, the mixture per expected-range code |
| `angle_histogram` | paper 000's angle-histogram localizers, methods `angle_histogram` and `sfml` |
| `histogram` | the angle-histogram maths of one observed scan |
| `histogram_tables` | the per-state reference tables of the angle-histogram localizers (basic, SFML) |
| `lattice_fans` | the state lattice and the ray fans from its cell centres the tables are read from |
| `table_cache` | the angle-histogram tables' memory and disk cache (`stack.maps.disk_cache`) |
| `map_resolution` | a method's own map resolution: the map coarsened on load |
| `memory` | what a lattice will hold, estimated before anything is built (`max_memory_mb`) |
| `belief` | the angle-histogram localizers' belief (per-slice scales, prediction, summary) |
"""
