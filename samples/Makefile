# An asset pipeline with shbake: probe -> SH coefficients -> irradiance matrices.
# Run from the repository: make -C samples   (SHBAKE= to use another binary).
SHBAKE ?= ../build/tools/shbake
OUT ?= out
PROBES := studio sky

.PHONY: all demo clean
all: $(foreach p,$(PROBES),$(OUT)/$(p).sh.json $(OUT)/$(p).matrix.json $(OUT)/$(p).matrix.glsl $(OUT)/$(p).sh.h \
       $(OUT)/$(p).irradiance-sh.exr $(OUT)/$(p).irradiance-exact.exr $(OUT)/$(p).diffuse-cube.exr $(OUT)/$(p).irradiance.png)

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

# Irradiance maps: from the nine coefficients, the brute-force reference at
# the same size, a cube cross of E/pi for a shader, and a PNG preview.
$(OUT)/%.irradiance-sh.exr: $(OUT)/%.sh.json
	$(SHBAKE) -q irradiance $< --size 64x32 -o $@

$(OUT)/%.irradiance-exact.exr: %.exr | $(OUT)
	$(SHBAKE) -q irradiance $< --method exact --size 64x32 -o $@

$(OUT)/%.diffuse-cube.exr: %.exr | $(OUT)
	$(SHBAKE) -q irradiance $< --lmax 4 --window auto --output-layout hcross --size 32 --quantity radiance -o $@

$(OUT)/%.irradiance.png: $(OUT)/%.sh.json
	$(SHBAKE) -q irradiance $< --size 256x128 --quantity radiance -o $@

clean:
	rm -rf $(OUT)
