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

# PRT (Sloan, Kautz & Snyder 2002): transfer baked into the sample Suzanne
# (Draco in, plain glTF out), and the lmax 4 lighting to render it with:
# B = albedo * sum_i L_i T_i (see shbake-prt(1)).
.PHONY: bake
bake: $(OUT)/suzanne-prt.glb $(OUT)/suzanne-prt-interreflected.glb $(OUT)/studio.sh4.json

$(OUT)/suzanne-prt.glb: suzanne-draco.glb | $(OUT)
	$(SHBAKE) -q prt $< --transfer shadowed --lmax 4 --rays 256 -o $@

$(OUT)/suzanne-prt-interreflected.glb: suzanne-draco.glb | $(OUT)
	$(SHBAKE) -q prt $< --transfer interreflected --lmax 4 --rays 256 -o $@

$(OUT)/studio.sh4.json: studio.exr | $(OUT)
	$(SHBAKE) -q project $< --lmax 4 -o $@

# Glossy PRT (Sloan, Kautz & Snyder 2002, §6): a shadowed transfer matrix per
# vertex under a Phong lobe, float and half precision (see shbake-prt(1),
# GLOSSY TRANSFER). Under the glTF material's own BRDF (--brdf material)
# Suzanne's material (roughness 1, metallic 0) is diffuse: suzanne-glossy.glb
# holds diffuse transfer vectors, the same bytes as suzanne-prt.glb's bake.
.PHONY: glossy
glossy: $(OUT)/suzanne-glossy.glb $(OUT)/suzanne-glossy-half.glb $(OUT)/suzanne-phong.glb

$(OUT)/suzanne-glossy.glb: suzanne-draco.glb | $(OUT)
	$(SHBAKE) -q prt $< --brdf material --transfer shadowed --lmax 4 --rays 256 -o $@

$(OUT)/suzanne-glossy-half.glb: suzanne-draco.glb | $(OUT)
	$(SHBAKE) -q prt $< --brdf phong=32 --precision half --lmax 4 --rays 256 -o $@

$(OUT)/suzanne-phong.glb: suzanne-draco.glb | $(OUT)
	$(SHBAKE) -q prt $< --brdf phong=32 --lmax 4 --rays 256 -o $@

# Rendering through software OpenGL (shbake-evaluate(1)): the baked meshes
# under both probes, PRT beside the 2001 paper's matrix shader, and a light
# turntable from the coefficient file, with its frame rate in turntable.json.
.PHONY: render
render: $(foreach p,$(PROBES),$(OUT)/suzanne-prt.$(p).png $(OUT)/suzanne-interreflected.$(p).png \
          $(OUT)/suzanne-matrix.$(p).png) $(OUT)/turntable.json

$(OUT)/suzanne-prt.%.png: $(OUT)/suzanne-prt.glb %.exr
	$(SHBAKE) -q evaluate $< --light $*.exr --shading prt -o $@

$(OUT)/suzanne-interreflected.%.png: $(OUT)/suzanne-prt-interreflected.glb %.exr
	$(SHBAKE) -q evaluate $< --light $*.exr --shading prt -o $@

$(OUT)/suzanne-matrix.%.png: suzanne-draco.glb %.exr | $(OUT)
	$(SHBAKE) -q evaluate $< --light $*.exr --shading matrix -o $@

$(OUT)/sky.sh4.json: sky.exr | $(OUT)
	$(SHBAKE) -q project $< --lmax 4 -o $@

$(OUT)/turntable.json: $(OUT)/suzanne-prt.glb $(OUT)/sky.sh4.json
	mkdir -p $(OUT)/turntable
	$(SHBAKE) evaluate $< --light $(OUT)/sky.sh4.json --background sh --frames 48 --size 256x256 \
	  --stats $@ -o $(OUT)/turntable/frame_%04d.png

# Speed against error (shbake-report(1)): the tables and plots the README
# embeds, written by shbake, never typed by hand: make -C samples report.
# Errors are deterministic; times are this machine's. The Suzanne report
# bakes transfer 30 times (minutes on two cores).
DOCS ?= ../docs/report
REPORT_TOLERANCE ?= 5%
.PHONY: report
report: $(foreach p,$(PROBES),$(DOCS)/$(p).txt) $(DOCS)/suzanne.txt

$(DOCS):
	mkdir -p $@

# Exit 3 (nothing meets the tolerance) is a finding, not a failure: the
# report is complete. The table goes through a temporary file, so a failed
# run leaves no partial table.
$(DOCS)/%.txt $(DOCS)/%.svg $(DOCS)/%.csv: %.exr | $(DOCS)
	$(SHBAKE) -q report $< --sun auto --tolerance $(REPORT_TOLERANCE) --svg $(DOCS)/$*.svg --csv $(DOCS)/$*.csv \
	  > $(DOCS)/$*.txt.tmp || [ $$? -eq 3 ]
	mv $(DOCS)/$*.txt.tmp $(DOCS)/$*.txt

$(DOCS)/suzanne.txt $(DOCS)/suzanne.svg $(DOCS)/suzanne.csv &: studio.exr suzanne-draco.glb | $(DOCS)
	$(SHBAKE) -q report studio.exr suzanne-draco.glb --lmax-max 4 --windows none,auto --tolerance $(REPORT_TOLERANCE) \
	  --svg $(DOCS)/suzanne.svg --csv $(DOCS)/suzanne.csv > $(DOCS)/suzanne.txt.tmp || [ $$? -eq 3 ]
	mv $(DOCS)/suzanne.txt.tmp $(DOCS)/suzanne.txt

clean:
	rm -rf $(OUT)
