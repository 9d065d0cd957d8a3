# An asset pipeline with shbake: probe -> SH coefficients -> irradiance matrices.
# Run from the repository: make -C samples   (SHBAKE= to use another binary).
SHBAKE ?= ../build/tools/shbake
OUT ?= out
PROBES := studio sky

.PHONY: all demo clean
all: $(foreach p,$(PROBES),$(OUT)/$(p).sh.json $(OUT)/$(p).matrix.json $(OUT)/$(p).matrix.glsl $(OUT)/$(p).sh.h)

# What the README's first command runs: print one probe's SH, write its matrices.
demo: $(OUT)/studio.matrix.glsl
	$(SHBAKE) project studio.exr
	@echo "matrices: $(OUT)/studio.matrix.glsl"

$(OUT):
	mkdir -p $@

# lmax 2: the nine coefficients of Ramamoorthi & Hanrahan 2001.
$(OUT)/%.sh.json: %.exr | $(OUT)
	$(SHBAKE) -q project $< --lmax 2 -o $@

$(OUT)/%.sh.h: %.exr | $(OUT)
	$(SHBAKE) -q project $< --lmax 2 -o $@

# Matrices from the coefficient file, not the probe: the JSON is the hand-off.
$(OUT)/%.matrix.json: $(OUT)/%.sh.json
	$(SHBAKE) -q matrix $< -o $@

$(OUT)/%.matrix.glsl: $(OUT)/%.sh.json
	$(SHBAKE) -q matrix $< -o $@

clean:
	rm -rf $(OUT)
