<?xml version="1.0" encoding="UTF-8"?>
<LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2" version="1.2" date="2026-12-14" time="11:30:41">
  <Units>
    <Metric linearUnit="meter" areaUnit="squareMeter" volumeUnit="cubicMeter" angularUnit="radians" directionUnit="radians" />
  </Units>
  <Application name="atn-viz" version="0.1.0" />
  <Alignments>
    <Alignment name="A1" length="140.0" staStart="0.0">
      
      <Profile>
        <ProfAlign name="A1">
          <PVI>0.0 5.0</PVI>
          <ParaCurve length="20.0">70.0 7.0</ParaCurve>
          <PVI>140.0 7.0</PVI>
        </ProfAlign>
      </Profile>
      <Cant name="A1" gauge="1.0">
        <CantStation station="50.0" appliedCant="0.0" curvature="cw" transitionType="cosine" />
        <CantStation station="70.0" appliedCant="0.0697564737441253" curvature="ccw" transitionType="cosine" />
      </Cant>
      <Feature name="atn-viz">
        <Property label="closed" value="false" />
        <Property label="frame" value="vertical" />
      </Feature>
    </Alignment>
  </Alignments>
</LandXML>
