# Sourced by bench/cpu_bvh_render.sh and bench/cpu_render_ab.sh (from the repository root): the
# CPU render benches' scenes. `scenes` is the name:integrator list ($SCENES overrides it) and
# `scene_json NAME` the scene file of NAME (the seed scenes, the course's reference Cornell box,
# bunny_cornell).
assets=../shared/assets
scene_json() {
    case $1 in
    cornell_reference) echo "$assets/seed-scenes/reference/cornell_reference.json" ;;
    bunny_cornell) echo "scenes/bench/bunny_cornell.json" ;;
    *) echo "$assets/seed-scenes/scenes/$1.json" ;;
    esac
}
scenes=${SCENES:-cornell_reference:path cornell_reference:bsdf cornell:path cornell:bsdf corntest:path mats:path \
microfacets:path DoFtest:path sphere:path test:path bunny_cornell:path}
