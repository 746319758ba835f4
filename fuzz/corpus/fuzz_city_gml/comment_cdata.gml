<?xml version="1.0" encoding="UTF-8"?>
<!-- <!DOCTYPE a> -->
<?pi x?>
<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0"
    xmlns:bldg="http://www.opengis.net/citygml/building/2.0" xmlns:gml="http://www.opengis.net/gml">
 <core:cityObjectMember><bldg:Building gml:id="BLDG_1">
  <gml:name><![CDATA[<!DOCTYPE a> <b>]]></gml:name><bldg:lod2MultiSurface><gml:MultiSurface>
   <gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList srsDimension="3">
     0 0 20 10 0 20 10 10 20 0 10 20 0 0 20</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon>
   </gml:surfaceMember>
   <gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList srsDimension="3">
     0 0 10 10 0 10 10 0 20 0 0 20 0 0 10</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon>
   </gml:surfaceMember>
  </gml:MultiSurface></bldg:lod2MultiSurface>
 </bldg:Building></core:cityObjectMember>
 <core:cityObjectMember><bldg:Building gml:id="BLDG_2">
  <bldg:lod1MultiSurface><gml:MultiSurface><gml:surfaceMember><gml:Polygon><gml:exterior>
   <gml:LinearRing><gml:posList srsDimension="3">20 0 10 30 0 10 30 10 10 20 0 10</gml:posList>
   </gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember></gml:MultiSurface>
  </bldg:lod1MultiSurface>
 </bldg:Building></core:cityObjectMember>
</core:CityModel>
