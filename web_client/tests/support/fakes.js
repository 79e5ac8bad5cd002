// Stand-ins for the page's parts in node (no WebGL): what the parts say (report), a viewport over a
// mesh whose vertex v sits at ( v, 0, 0 ), an API with straight chain previews, a NetEditor on them.
import { Vector3 } from 'three';
import { NetEditor } from '../../src/features/NetEditor.js';

/** Records what the parts say on the page. */
export function fakeReport() {

	const said = { info: [], warn: [], error: [], clears: 0 };
	return {
		said,
		info: ( text ) => {

			said.info.push( text );
			return { remove() {}, textContent: text };

		},
		warn: ( text ) => said.warn.push( text ),
		error: ( e ) => said.error.push( e ),
		clear: () => said.clears ++,
		clearScopes: ( scopes ) => {

			said.clears ++;
			said.cleared = ( said.cleared || [] ).concat( [ scopes ] );

		},
	};

}

/** A viewport with a mesh whose vertex v sits at ( v, 0, 0 ); records what is drawn on it. */
export function fakeView() {

	const view = {
		radius: 10,
		onMiss() {},
		onDoubleClick() {},
		markers: [],
		lines: [],
		pickHandler: null,
		surface: {
			position: ( v ) => new Vector3( v, 0, 0 ),
			nearestVertex: ( p ) => Math.round( p[ 0 ] ),
			resetColors() {},
			colorFaces() {},
		},
		clearOverlay() {

			view.markers = [];
			view.lines = [];

		},
		addFeatureMarker: ( vertex, label, options ) => view.markers.push( { vertex, label, ...options } ),
		addPolyline: ( points, options ) => view.lines.push( { points, ...options } ),
		onPick: ( fn ) => {

			view.pickHandler = fn;

		},
	};
	return view;

}

/** An API whose path() answers a straight line between the two vertices. */
export function fakeApi() {

	const api = {
		paths: [],
		path: ( mesh, from, to ) => {

			api.paths.push( [ mesh, from, to ] );
			return Promise.resolve( { vertices: [ from, to ], points: [ [ from, 0, 0 ], [ to, 0, 0 ] ] } );

		},
	};
	return api;

}

export function makeEditor( { meshes = { a: 'mesh-a', b: 'mesh-b' } } = {} ) {

	const views = { a: fakeView(), b: fakeView() };
	const api = fakeApi();
	const report = fakeReport();
	const editor = new NetEditor( { api, views, meshId: ( side ) => meshes[ side ] || null, report } );
	return { editor, views, api, report };

}
